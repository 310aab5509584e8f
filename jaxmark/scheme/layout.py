"""Patch layout (Section IV.B): key-seeded candidate centres, radii and reference
directions on the smoothed, normalized mesh.

A candidate's centre is the first intersection of a key-seeded ray from the
centre of mass (the origin of the normalized frame) with the smoothed mesh, as
the paper suggests. The hit is kept as a point inside a face (face index and
barycentric coordinates), not snapped to a vertex, so that small changes of
the mesh move the centre continuously.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import numpy as np


class Candidates(NamedTuple):
    """Key-seeded candidate patches, in the order they are tried.

    directions (N, 3) unit ray directions, radii (N,) L_M, references (N, 3)
    unit vectors fixing each patch's zero angle.
    """

    directions: np.ndarray
    radii: np.ndarray
    references: np.ndarray


def draw_candidates(streams, n: int, radius_min: float, radius_max: float) -> Candidates:
    """Draw ``n`` candidates from the key's centre, radius and reference streams."""
    d = np.array(jax.random.normal(streams.centres, (n, 3)))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    r = np.asarray(jax.random.uniform(streams.radii, (n,), minval=radius_min, maxval=radius_max))
    ref = np.array(jax.random.normal(streams.reference, (n, 3)))
    ref /= np.linalg.norm(ref, axis=1, keepdims=True)
    return Candidates(directions=d, radii=r, references=ref)


class RayCaster:
    """First intersections of rays from the origin with one mesh (V (n, 3), F (m, 3)).

    Faces are prefiltered by their bounding spheres (centroid, radius), then
    tested exactly by Möller-Trumbore with a scale-free tolerance.
    """

    def __init__(self, vertices: np.ndarray, faces: np.ndarray):
        tri = vertices[faces]
        self._v0 = tri[:, 0]
        self._e1 = tri[:, 1] - tri[:, 0]
        self._e2 = tri[:, 2] - tri[:, 0]
        self._c = tri.mean(axis=1)
        self._c2 = np.einsum("ij,ij->i", self._c, self._c)
        self._r = np.sqrt(((tri - self._c[:, None]) ** 2).sum(-1).max(axis=1)) * (1 + 1e-9)

    def first_hit(self, direction: np.ndarray):
        """(face index, barycentric (3,), t) of the nearest hit at t > 0, or None."""
        proj = self._c @ direction
        near = (self._c2 - proj**2 <= self._r**2) & (proj > -self._r)
        idx = np.flatnonzero(near)
        if len(idx) == 0:
            return None
        v0, e1, e2 = self._v0[idx], self._e1[idx], self._e2[idx]
        p = np.cross(direction, e2)
        det = np.einsum("ij,ij->i", e1, p)
        ok = np.abs(det) > 1e-300
        inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
        s = -v0
        bu = np.einsum("ij,ij->i", s, p) * inv
        q = np.cross(s, e1)
        bv = (q @ direction) * inv
        t = np.einsum("ij,ij->i", e2, q) * inv
        tol = 1e-12
        hit = ok & (bu >= -tol) & (bv >= -tol) & (bu + bv <= 1 + tol) & (t > 0)
        if not np.any(hit):
            return None
        h = np.flatnonzero(hit)
        k = h[np.argmin(t[h])]
        b = np.clip(np.array([1.0 - bu[k] - bv[k], bu[k], bv[k]]), 0.0, None)
        return int(idx[k]), b / b.sum(), float(t[k])
