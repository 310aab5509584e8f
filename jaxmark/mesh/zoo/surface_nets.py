"""Meshing an implicit surface (the zero set of a function) by surface nets on a lattice.

The vertices are projected onto the analytic surface by Newton steps, so they lie on
it whatever the lattice; the lattice's rotation and shift only choose the sampling,
which gives independent tessellations of one surface. :func:`smin` and
:func:`torus_sdf` are the pieces the implicit shapes are built from.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

__all__ = ["AmbiguousCell", "smin", "surface_net", "torus_sdf"]


def _project(fun, p: np.ndarray, steps: int = 3) -> np.ndarray:
    """Newton steps along the gradient onto the zero set of ``fun`` (numerical gradient)."""
    eps = 1e-7
    for _ in range(steps):
        val = fun(p)
        g = np.stack([(fun(p + e) - val) / eps for e in np.eye(3) * eps], axis=1)
        p = p - (val / np.maximum(np.einsum("ij,ij->i", g, g), 1e-12))[:, None] * g
    return p


class AmbiguousCell(RuntimeError):
    """The lattice met the surface in an ambiguous configuration (a non-manifold result)."""


def _vertex_manifold(f: np.ndarray, n_v: int) -> bool:
    """Whether the faces around every vertex form a single fan (edge-manifold, oriented)."""
    m = len(f)
    key_out = (f * n_v + np.roll(f, -1, axis=1)).ravel()  # corner (i, k): edge f[i,k] -> f[i,k+1]
    key_in = (f * n_v + np.roll(f, 1, axis=1)).ravel()  # edge f[i,k] -> f[i,k-1]
    order = np.argsort(key_out)
    pos = np.clip(np.searchsorted(key_out, key_in, sorter=order), 0, 3 * m - 1)
    hit = key_out[order[pos]] == key_in
    src = np.nonzero(hit)[0]
    g = coo_matrix((np.ones(len(src)), (src, order[pos[hit]])), shape=(3 * m, 3 * m))
    n_fans, _ = connected_components(g, directed=False)
    return n_fans == len(np.unique(f))


def surface_net(
    fun, hull: np.ndarray, h: float, rot: np.ndarray, shift: np.ndarray, smooth: int = 6
):
    """A mesh of the zero set of ``fun`` (negative inside) by surface nets on a lattice.

    The lattice of spacing ``h`` has axes ``rot`` and origin offset ``shift`` (both only
    choose the sampling) and covers the points ``hull`` with a margin of three cells. One
    vertex per cell that the surface crosses (the mean of the edge crossings, then projected
    onto the surface), one quad per lattice edge that it crosses, split along the shorter
    diagonal; then a few rounds of Laplacian smoothing, each followed by a projection back
    onto the surface. Raises ``AmbiguousCell`` where the result would not be manifold.
    """
    q = (hull - shift) @ rot
    qlo, qhi = np.floor(q.min(0) / h) - 3, np.ceil(q.max(0) / h) + 3
    axes = [h * np.arange(qlo[a], qhi[a] + 1) for a in range(3)]
    qq = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)
    world = qq @ rot.T + shift
    val = fun(world.reshape(-1, 3)).reshape(world.shape[:3])
    inside = val < 0
    if inside[[0, -1]].any() or inside[:, [0, -1]].any() or inside[:, :, [0, -1]].any():
        raise RuntimeError("the implicit surface reaches the lattice boundary")
    shape = np.array(inside.shape)
    cells = shape - 1
    cid = -np.ones(cells, np.int64)
    occ = np.zeros(cells, np.int64)
    for dx in (0, 1):
        for dy in (0, 1):
            for dz in (0, 1):
                occ += inside[dx : dx + cells[0], dy : dy + cells[1], dz : dz + cells[2]]
    active = (occ > 0) & (occ < 8)
    cid[active] = np.arange(active.sum())
    n_v = int(active.sum())
    acc = np.zeros((n_v, 3))
    cnt = np.zeros(n_v)
    quads = []
    for ax in range(3):
        sl0 = [slice(None)] * 3
        sl1 = [slice(None)] * 3
        sl0[ax] = slice(0, -1)
        sl1[ax] = slice(1, None)
        a_in, b_in = inside[tuple(sl0)], inside[tuple(sl1)]
        cross = a_in != b_in
        idx = np.argwhere(cross)
        va = val[tuple(sl0)][cross]
        vb = val[tuple(sl1)][cross]
        t = (va / (va - vb))[:, None]
        pa = world[tuple(sl0)][cross]
        pb = world[tuple(sl1)][cross]
        xp = pa + t * (pb - pa)
        o1, o2 = (ax + 1) % 3, (ax + 2) % 3
        ring = []
        for d1, d2 in ((-1, -1), (0, -1), (0, 0), (-1, 0)):
            c = idx.copy()
            c[:, o1] += d1
            c[:, o2] += d2
            ring.append(cid[c[:, 0], c[:, 1], c[:, 2]])
        quad = np.stack(ring, axis=1)
        flip = ~a_in[cross]  # inside at the upper end: the outward normal is -axis
        quad[flip] = quad[flip][:, ::-1]
        quads.append(quad)
        for k in range(4):
            np.add.at(acc, quad[:, k], xp)
            np.add.at(cnt, quad[:, k], 1.0)
    quads = np.concatenate(quads)
    if (quads < 0).any():
        raise RuntimeError("surface net: a crossing edge without its four cells")
    v = _project(fun, acc / cnt[:, None], steps=4)
    und = np.sort(np.concatenate([quads[:, [k, (k + 1) % 4]] for k in range(4)]), axis=1)
    keys, counts = np.unique(und[:, 0] * n_v + und[:, 1], return_counts=True)
    if (counts != 2).any():
        raise AmbiguousCell("a lattice face with four crossings")
    e = np.stack([keys // n_v, keys % n_v], axis=1)
    adj = coo_matrix(
        (np.ones(2 * len(e)), (np.r_[e[:, 0], e[:, 1]], np.r_[e[:, 1], e[:, 0]])),
        shape=(n_v, n_v),
    ).tocsr()
    deg = np.asarray(adj.sum(axis=1)).ravel()
    for _ in range(smooth):
        v = v + 0.5 * (adj @ v / deg[:, None] - v)
        v = _project(fun, v, steps=2)
    d02 = np.linalg.norm(v[quads[:, 0]] - v[quads[:, 2]], axis=1)
    d13 = np.linalg.norm(v[quads[:, 1]] - v[quads[:, 3]], axis=1)
    short = (d02 <= d13)[:, None]
    t1 = np.where(short, quads[:, [0, 1, 2]], quads[:, [0, 1, 3]])
    t2 = np.where(short, quads[:, [0, 2, 3]], quads[:, [1, 2, 3]])
    f = np.concatenate([t1, t2]).astype(np.int64)
    if not _vertex_manifold(f, n_v):
        raise AmbiguousCell("a lattice cell crossed by two sheets")
    return v, f


def smin(a: np.ndarray, b: np.ndarray, k: float) -> np.ndarray:
    """An analytic smooth minimum (a blend of width about ``k``)."""
    return -k * np.logaddexp(-a / k, -b / k)


def torus_sdf(p, center, axis, big, small):
    """The signed distance to a torus (core circle of radius ``big`` about ``axis``)."""
    d = p - np.asarray(center)
    ax = np.asarray(axis, dtype=np.float64)
    ax = ax / np.linalg.norm(ax)
    z = d @ ax
    rho = np.sqrt(np.maximum(np.einsum("ij,ij->i", d, d) - z * z, 0.0))
    return np.sqrt((rho - big) ** 2 + z * z) - small
