"""The winding-number fold test of 273c0bd (session 16: tried, measured, reverted), kept here
for the probes: the share of the chart disk that the region's faces do not cover exactly once."""
import numpy as np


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


def winding_share(xy: np.ndarray, radius: float) -> float:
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
