"""Patch charts (Section IV.B): each point of a patch gets (l, xi), a geodesic
distance from the patch centre and an angle.

* l: libigl heat-method distance on the smoothed, normalized mesh, from the
  centre point (a barycentric blend of the distances from its face's vertices,
  so the chart moves continuously with the mesh).
* xi: the azimuth of the vertex's offset from the centre, projected on the
  tangent plane at the centre. The tangent plane's normal is the area- and
  distance-weighted mean face normal around the centre (a smooth function of
  the mesh), and xi = 0 points from the centre toward a key-seeded reference
  POINT on the smoothed surface about L_M / 2 away (the first hit of a ray
  tilted from the centre's ray toward the key's reference direction), as the
  paper's zero-angle point on an isocurve. A reference point lies on the
  surface, so its offset is nearly tangent and its projection never vanishes:
  a fixed reference DIRECTION projected on the tangent plane degenerates where
  it nears the normal, and there a tiny tilt of the normal (the watermark
  itself tilts it) turned the whole azimuth — the fandisk's worst patch had a
  projected reference of length 0.27 and stalled the closed loop.

This replaces the paper's integral angle (eqs 25-26), whose zero-angle
geodesic path and isocurve arc lengths are not smooth functions of the mesh;
the chart is (l cos xi, l sin xi) = l * t / |t|, t the tangential offset: an
azimuthal-equidistant map of the patch.

A chart is rejected (the candidate is skipped) when any face wholly inside the
patch has a parameter-plane area below ``fold_ratio`` of its surface area,
which is how a fold of the map shows (faces across the cut locus).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class Chart(NamedTuple):
    """One patch's chart.

    Attributes:
        centre: (3,) centre point on the smoothed normalized mesh.
        radius: L_M.
        faces: (p,) indices of the faces that reach inside l < L_M.
        xy: (n, 2) parameter-plane coordinates of every vertex (l cos xi, l sin xi);
            only the vertices of ``faces`` are meaningful.
        l: (n,) geodesic distance of every vertex.
    """

    centre: np.ndarray
    radius: float
    faces: np.ndarray
    xy: np.ndarray
    l: np.ndarray


def build_chart(
    vertices: np.ndarray,
    faces: np.ndarray,
    face_normals: np.ndarray,
    face_areas: np.ndarray,
    geodesics,
    hit_face: int,
    hit_bary: np.ndarray,
    radius: float,
    reference_point: np.ndarray,
    fold_ratio: float,
) -> Chart | None:
    """The chart of one candidate patch, or None when it folds (see module doc)."""
    fv = faces[hit_face]
    l = geodesics.distance_from_point(fv, hit_bary)
    centre = hit_bary @ vertices[fv]
    lf = l[faces]
    l_face = lf.mean(axis=1)
    near = l_face < 0.5 * radius
    w = (1.0 - (l_face[near] / (0.5 * radius)) ** 2) ** 2 * face_areas[near]
    normal = w @ face_normals[near]
    nn = np.linalg.norm(normal)
    if not nn > 0:
        return None
    normal /= nn
    off_ref = reference_point - centre
    e1 = off_ref - (off_ref @ normal) * normal
    n1 = np.linalg.norm(e1)
    if n1 < 0.1 * radius:
        return None
    e1 /= n1
    e2 = np.cross(normal, e1)
    inside = lf.min(axis=1) < radius
    patch_faces = np.flatnonzero(inside)
    verts = np.unique(faces[patch_faces])
    off = vertices[verts] - centre
    t = np.stack([off @ e1, off @ e2], axis=1)
    rho = np.linalg.norm(t, axis=1)
    scale = np.divide(l[verts], rho, out=np.zeros_like(rho), where=rho > 0)
    xy = np.zeros((len(vertices), 2))
    xy[verts] = t * scale[:, None]
    full = patch_faces[lf[patch_faces].max(axis=1) < radius]
    p = xy[faces[full]]
    a_xy = 0.5 * (
        (p[:, 1, 0] - p[:, 0, 0]) * (p[:, 2, 1] - p[:, 0, 1])
        - (p[:, 2, 0] - p[:, 0, 0]) * (p[:, 1, 1] - p[:, 0, 1])
    )
    if np.any(a_xy < fold_ratio * face_areas[full]):
        return None
    return Chart(centre=centre, radius=float(radius), faces=patch_faces, xy=xy, l=l)
