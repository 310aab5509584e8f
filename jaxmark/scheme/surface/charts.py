"""Patch charts (Section IV.B): each point of the surface near a patch gets a
distance l from the centre and an angle xi, as a function of its POSITION.

The paper charts a patch by geodesic distance on a smoothed copy and an integral
angle; both hang on the triangles (a smoothing by graph weights, a distance on
the edges). Here the chart of a point p is the azimuthal-equidistant map of the
sphere of curvature k that osculates the surface at the centre c:

    t = ((p - c) . e1, (p - c) . e2),  h = (p - c) . nu,
    l = atan2(k |t|, 1 + k h) / k      (|t| / (1 + k h) as k -> 0),
    (X, Y) = l t / |t|,  xi = atan2(Y, X).

For a sphere of curvature k through c this is the geodesic distance and azimuth;
for a plane (k = 0) it is the orthogonal projection. It is smooth in p and in
the patch frame (c, e1, e2, nu, k), so the coefficients are smooth functions of
the vertices, and the same for every tessellation of the same surface.

The patch's faces are those of the connected region, around the centre's face,
of faces with a corner at l < L_M. A candidate is skipped when its chart folds:
when the faces of that region whose chart image is reversed (negative signed
area) weigh more than ``fold_ratio`` of the others (another sheet entered the
chart, or the surface turns over).
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
import scipy.sparse.csgraph as csg


def chart_xy(p, c, e1, e2, nu, k):
    """Chart coordinates (..., 2) of points p (..., 3) (numpy; see the module doc)."""
    d = p - c
    t1, t2, h = d @ e1, d @ e2, d @ nu
    rt = np.sqrt(t1 * t1 + t2 * t2 + 1e-300)
    if abs(k) < 1e-9:
        l = rt / (1.0 + k * h)
    else:
        l = np.arctan2(k * rt, 1.0 + k * h) / k
    s = l / rt
    return np.stack([t1 * s, t2 * s], axis=-1)


def chart_xy_jax(p, c, e1, e2, nu, k):
    """:func:`chart_xy` for traced k (inside jit): the k -> 0 limit by a safe branch."""
    d = p - c
    t1, t2, h = d @ e1, d @ e2, d @ nu
    rt = jnp.sqrt(t1 * t1 + t2 * t2 + 1e-300)
    small = jnp.abs(k) < 1e-9
    kk = jnp.where(small, 1.0, k)
    l = jnp.where(small, rt / (1.0 + k * h), jnp.arctan2(kk * rt, 1.0 + kk * h) / kk)
    s = l / rt
    return jnp.stack([t1 * s, t2 * s], axis=-1)


def signed_areas(xy: np.ndarray) -> np.ndarray:
    """Signed chart-plane areas (F,) of faces with corner coordinates xy (F, 3, 2)."""
    return 0.5 * (
        (xy[:, 1, 0] - xy[:, 0, 0]) * (xy[:, 2, 1] - xy[:, 0, 1])
        - (xy[:, 2, 0] - xy[:, 0, 0]) * (xy[:, 1, 1] - xy[:, 0, 1])
    )


def patch_faces(surface, frame, fold_ratio: float):
    """(faces (p,), fold) of a patch: the connected region of faces reaching l < L_M
    around the centre's face, and the reversed share of its chart area; faces is
    None when the chart folds (fold > fold_ratio)."""
    v, f = surface.vertices, surface.faces
    xy = chart_xy(v, frame.centre, frame.e1, frame.e2, frame.normal, frame.curvature)
    l = np.hypot(xy[:, 0], xy[:, 1])
    cand = np.flatnonzero(l[f].min(axis=1) < frame.radius)
    where = np.searchsorted(cand, frame.face)
    if where >= len(cand) or cand[where] != frame.face:
        return None, 1.0
    _, lab = csg.connected_components(surface.adjacency[cand][:, cand], directed=False)
    faces = cand[lab == lab[where]]
    a = signed_areas(xy[f[faces]])
    pos = a[a > 0].sum()
    fold = float(-a[a < 0].sum() / pos) if pos > 0 else 1.0
    return (faces if fold <= fold_ratio else None), fold
