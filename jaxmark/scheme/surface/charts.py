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
another sheet entered the chart, or the surface turns over. The test is on the
chart plane, cut into square cells of side ``FOLD_CELL`` L_M: each face's chart
area goes to the cell of its chart centroid, a cell is folded when its reversed
area exceeds a third of its forward area, and the chart folds when its folded
cells hold more than ``fold_ratio`` of its area (:func:`fold_share`). Noise that
flips single triangles of a fine mesh reverses a few percent of each cell (the
signed-area quadrature integrates through such folds); another sheet or the
surface turned over onto itself reverses as much as it keeps. The rule once
counted reversed faces one by one, a property of the triangles rather than of the
surface: on igea (134k vertices) under 0.7% noise every candidate's reversed faces
weighed 4-7% of its area, so no patch could be placed, and a detection tried all
256 candidates at every scale (120-220 s); with the cells (and the window
coherence of :mod:`.layout`) it places 7 in 5.6 s.
Cells of L_M / 8 rather than / 16: on the horse under 0.7% noise the crumpling
reaches a sixteenth of L_M (folded cells: median 8.9% of a chart at L_M / 16,
2.7% at L_M / 8); a fold or another sheet smaller than an eighth of the patch
moves its coefficients little, the quadrature integrating through it.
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


FOLD_CELL = 1.0 / 8.0
"""The side of the fold test's chart cells, in units of L_M (module docstring)."""


def fold_share(xy: np.ndarray, cell: float) -> float:
    """The folded share of the chart area of faces with corner coordinates xy
    (F, 3, 2), in square cells of side ``cell`` (each face in the cell of its chart
    centroid): a cell is folded when its reversed area exceeds a third of its
    forward area (where one sheet lies, reversed triangles of noise are a few
    percent of it; another sheet, or the surface turned over onto itself, is as
    large as it); the share is the folded cells' area over all cells'."""
    a = signed_areas(xy)
    ij = np.floor(xy.mean(axis=1) / cell).astype(np.int64)
    ij -= ij.min(axis=0)
    _, inv = np.unique(ij[:, 0] * (int(ij[:, 1].max()) + 1) + ij[:, 1], return_inverse=True)
    fwd = np.bincount(inv, weights=np.maximum(a, 0.0))
    rev = np.bincount(inv, weights=np.maximum(-a, 0.0))
    total = float((fwd + rev).sum())
    folded = rev > fwd / 3.0
    return float((fwd + rev)[folded].sum() / total) if total > 0 else 1.0


def patch_faces(surface, frame, fold_ratio: float):
    """(faces (p,), fold) of a patch: the connected region of faces reaching l < L_M
    around the centre's face, and its chart's reversed share (:func:`fold_share` in
    cells of ``FOLD_CELL`` L_M); faces is None when the chart folds (fold >
    fold_ratio)."""
    v, f = surface.vertices, surface.faces
    xy = chart_xy(v, frame.centre, frame.e1, frame.e2, frame.normal, frame.curvature)
    l = np.hypot(xy[:, 0], xy[:, 1])
    # Three minima, not l[f].min(axis=1): that took 3.8 of the 7.6 ms of a bunny call.
    nearest = np.minimum(np.minimum(l[f[:, 0]], l[f[:, 1]]), l[f[:, 2]])
    cand = np.flatnonzero(nearest < frame.radius)
    where = np.searchsorted(cand, frame.face)
    if where >= len(cand) or cand[where] != frame.face:
        return None, 1.0
    _, lab = csg.connected_components(surface.adjacency[cand][:, cand], directed=False)
    faces = cand[lab == lab[where]]
    fold = fold_share(xy[f[faces]], FOLD_CELL * frame.radius)
    return (faces if fold <= fold_ratio else None), fold
