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
another sheet entered the chart, or the surface turns over onto itself. The test
is the chart map's winding number (degree) on a lattice of the disk l < L_M: the
signed count of the region's faces covering each point. Where one sheet lies it
is 1; a sheet turned over onto another, or a reversed sheet over a forward one,
gives 0; two forward sheets give 2. The chart folds when more than ``fold_ratio``
of the lattice is not covered exactly once (:func:`fold_share`). The winding
number at a point depends only on how the region's rim winds around it, so folds
of single triangles, which noise makes by the thousand on a fine mesh, leave it 1
exactly; the signed-area quadrature integrates through them in the same way.

History. The rule once counted reversed faces one by one, a property of the
triangles rather than of the surface: on igea (134k vertices) under 0.7% noise
every candidate's reversed faces weighed 4-7% of its area, so no patch could be
placed. Then it counted reversed area in chart cells of L_M / 8 (a cell folded
where its reversed area exceeded a third of its forward area): noise still
raised that share on fine meshes by about 0.01 (steep cells near a fold fill with
crumpled triangles, whose reversed part grows with the noise), against a
threshold of 0.01, and it flipped layouts (docs/design.md, "The fold test: the
chart's winding number").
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


FOLD_GRID = 24
"""Grid points per L_M of the fold test's sample lattice (:func:`fold_share`)."""

FOLD_REACH = 0.95
"""The fold test samples the chart disk out to this fraction of L_M: every point
inside the disk lies in a face with a corner at l < L_M, up to the faces that
straddle the rim."""


def _covers(t, px, py, sign):
    """The signed count (+-1 or 0) of each triangle t (N, 3, 2), made counter-clockwise,
    covering the point (px, py): inside when every edge function is positive, or zero
    on a top-left edge. Each edge function is evaluated from the edge's
    lexicographically first end, so the two triangles that share an edge get it
    with exactly opposite signs, and a point on the edge counts once."""
    hit = np.ones(len(t), dtype=bool)
    for a, b in ((0, 1), (1, 2), (2, 0)):
        pa, pb = t[:, a], t[:, b]
        dx, dy = pb[:, 0] - pa[:, 0], pb[:, 1] - pa[:, 1]
        swap = (pa[:, 0] > pb[:, 0]) | ((pa[:, 0] == pb[:, 0]) & (pa[:, 1] > pb[:, 1]))
        o = np.where(swap[:, None], pb, pa)
        q = np.where(swap[:, None], pa, pb)
        e = (q[:, 0] - o[:, 0]) * (py - o[:, 1]) - (q[:, 1] - o[:, 1]) * (px - o[:, 0])
        e = np.where(swap, -e, e)
        top_left = (dy < 0) | ((dy == 0) & (dx < 0))
        hit &= (e > 0) | ((e == 0) & top_left)
    return np.where(hit, sign, 0)


def fold_share(xy: np.ndarray, radius: float) -> float:
    """The share of the chart disk that the region's faces (corner coordinates xy,
    (F, 3, 2)) do not cover exactly once: the disk sampled on a lattice of spacing
    ``radius / FOLD_GRID`` out to ``FOLD_REACH`` radius, and at each point the
    winding number of the chart map (the signed count of the faces covering it).
    A fold of the surface onto itself or another sheet gives 0 or 2 there; folds of
    single triangles (noise) leave the winding number 1, since it depends on where
    the region's rim maps only (the module doc)."""
    h = radius / FOLD_GRID
    g = xy / h - 0.5  # lattice points at integer g: chart points (i + 1/2) h
    area2 = (g[:, 1, 0] - g[:, 0, 0]) * (g[:, 2, 1] - g[:, 0, 1]) - (g[:, 2, 0] - g[:, 0, 0]) * (
        g[:, 1, 1] - g[:, 0, 1]
    )
    keep = area2 != 0.0
    g, sign = g[keep], np.sign(area2[keep]).astype(np.int64)
    g = np.where((sign < 0)[:, None, None], g[:, [0, 2, 1]], g)  # counter-clockwise
    lo = np.ceil(g.min(axis=1)).astype(np.int64)
    hi = np.floor(g.max(axis=1)).astype(np.int64)
    ni = np.maximum(hi[:, 0] - lo[:, 0] + 1, 0)
    nj = np.maximum(hi[:, 1] - lo[:, 1] + 1, 0)
    count = ni * nj
    face = np.repeat(np.arange(len(g)), count)
    k = np.arange(int(count.sum())) - np.repeat(np.cumsum(count) - count, count)
    pi = lo[face, 0] + k // nj[face]
    pj = lo[face, 1] + k % nj[face]
    s = _covers(g[face], pi.astype(float), pj.astype(float), sign[face])
    m = FOLD_GRID + 1
    near = (np.abs(pi) <= m) & (np.abs(pj) <= m)
    degree = np.zeros((2 * m + 1, 2 * m + 1), dtype=np.int64)
    np.add.at(degree, (pi[near] + m, pj[near] + m), s[near])
    c = np.arange(-m, m + 1) + 0.5
    inside = np.hypot(c[:, None], c[None, :]) < FOLD_REACH * FOLD_GRID
    return float(np.mean(degree[inside] != 1))


def patch_faces(surface, frame, fold_ratio: float):
    """(faces (p,), fold) of a patch: the connected region of faces reaching l < L_M
    around the centre's face, and the share of its chart disk not covered exactly
    once (:func:`fold_share`); faces is None when the chart folds (fold >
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
    fold = fold_share(xy[f[faces]], frame.radius)
    return (faces if fold <= fold_ratio else None), fold
