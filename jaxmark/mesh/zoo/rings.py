"""Tessellating a parametric surface ``fun(t, phi)`` in rings of near-equilateral triangles.

The rings are spaced evenly in arclength, so that ``n`` sets the resolution and never
the surface: two values of ``n``, or a jittered sampling, tessellate the same analytic
surface, which is what a test of tessellation independence needs.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from jaxmark.mesh.zoo.common import SQ3, TAU, MeshArrays

__all__ = ["ring_mesh"]


def _zip_rings(ia: np.ndarray, a: np.ndarray, ib: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Triangulate the strip between ring A (lower t) and ring B (higher t).

    ``a`` and ``b`` are the increasing (unwrapped) angles of the rings' vertices. The
    triangles are made by merging the two angle sequences, so every triangle is
    counter-clockwise in the (angle, t) parameter plane and the strip is covered once.
    """
    p, q = len(ia), len(ib)
    d = np.mod(b - a[0] + np.pi, TAU) - np.pi
    s = int(np.argmin(np.abs(d)))
    order = (s + np.arange(q)) % q
    jb = ib[order]
    bu = a[0] + d[s] + np.mod(b[order] - b[s], TAU)
    ev = np.concatenate([a[1:], [a[0] + TAU], bu[1:], [bu[0] + TAU]])
    kind = np.concatenate([np.zeros(p, bool), np.ones(q, bool)])
    srt = np.argsort(ev, kind="stable")
    kb = kind[srt]
    i = np.cumsum(~kb) - (~kb)
    j = np.cumsum(kb) - kb
    ta = np.stack([ia[i % p], ia[(i + 1) % p], jb[j % q]], axis=1)
    tb = np.stack([ia[i % p], jb[(j + 1) % q], jb[j % q]], axis=1)
    return np.where(kb[:, None], tb, ta)


def ring_mesh(
    fun: Callable[[np.ndarray, np.ndarray], np.ndarray],
    t0: float,
    t1: float,
    ends: str,
    n: int,
    jitter: float,
    seed: int,
) -> MeshArrays:
    """Tessellate the parametric surface ``fun(t, phi)`` (``phi`` 2 pi periodic) in rings.

    ``ends``: ``"poles"`` (``fun(t0, .)`` and ``fun(t1, .)`` are single points: a closed
    genus-0 surface), ``"open"`` (two boundary rings), ``"periodic"`` (``fun`` is also
    periodic in ``t`` with period ``t1 - t0``: a torus) or ``"pole_open"`` (a disk: a pole at
    ``t0``, the boundary at ``t1``). The rings are spaced evenly in the mean arclength along
    ``t``, their vertices evenly in arclength along the ring, with about equilateral
    triangles of the edge length that gives ``n`` vertices. The sampling only chooses
    points of the surface; the surface itself is ``fun``'s image, whatever ``n``.
    """
    n_t, n_p = 513, 256
    tr = np.linspace(t0, t1, n_t)
    pf = np.linspace(0.0, TAU, n_p + 1)
    grid = fun(tr[:, None], pf[None, :])
    circ = np.linalg.norm(np.diff(grid, axis=1), axis=-1).sum(axis=1)
    step = np.linalg.norm(np.diff(grid[:, :-1], axis=0), axis=-1).mean(axis=1)
    s = np.concatenate([[0.0], np.cumsum(step)])
    total = s[-1]
    area = float(np.sum(0.5 * (circ[1:] + circ[:-1]) * step))
    h = np.sqrt(2.0 * area / (SQ3 * n))
    k_rows = max(3, int(round(total / (0.5 * SQ3 * h))))
    rows = {
        "poles": np.arange(1, k_rows),
        "open": np.arange(k_rows + 1),
        "periodic": np.arange(k_rows),
        "pole_open": np.arange(1, k_rows + 1),
    }[ends]
    t_rows = np.interp(total * np.arange(k_rows + 1) / k_rows, s, tr)
    gaps = np.diff(t_rows)
    t_k = t_rows[rows]
    # arclength along each ring, for an even spacing of its vertices
    ring = fun(t_k[:, None], pf[None, :])
    cum = np.concatenate(
        [np.zeros((len(rows), 1)), np.cumsum(np.linalg.norm(np.diff(ring, axis=1), axis=-1), 1)],
        axis=1,
    )
    m_k = np.maximum(3, np.rint(cum[:, -1] / h).astype(np.int64))
    frac = cum / cum[:, -1:]
    rng = np.random.default_rng(seed)
    start = 1 if ends in ("poles", "pole_open") else 0
    ts, phis, rings = [], [], []
    count = start
    for k, r in enumerate(rows):
        m = int(m_k[k])
        if jitter > 0:
            phase = rng.uniform(0.0, 1.0)
            u = (phase + np.arange(m) + 0.5 * jitter * rng.uniform(-1.0, 1.0, m)) / m
        else:
            u = (0.5 * (r % 2) + np.arange(m)) / m
        phi = TAU * np.floor(u) + np.interp(np.mod(u, 1.0), frac[k], pf)
        boundary = (ends == "open" and r in (0, k_rows)) or (ends == "pole_open" and r == k_rows)
        t = np.full(m, t_k[k])
        if jitter > 0 and not boundary:
            lower = gaps[r - 1] if r >= 1 else gaps[-1]
            upper = gaps[r] if r < k_rows else lower
            t = t + 0.5 * jitter * min(lower, upper) * rng.uniform(-1.0, 1.0, m)
        ts.append(t)
        phis.append(phi)
        rings.append((np.arange(count, count + m), phi))
        count += m
    tv = np.concatenate(ts)
    pv = np.concatenate(phis)
    verts = [fun(tv, pv)]
    faces = [_zip_rings(*rings[k], *rings[k + 1]) for k in range(len(rings) - 1)]
    if ends == "periodic":
        faces.append(_zip_rings(*rings[-1], *rings[0]))
    if start:
        verts.insert(0, fun(np.array([t0]), np.array([0.0])))
        ib = rings[0][0]
        faces.append(np.stack([np.zeros_like(ib), np.roll(ib, -1), ib], axis=1))
    if ends == "poles":
        ia = rings[-1][0]
        faces.append(np.stack([ia, np.roll(ia, -1), np.full_like(ia, count)], axis=1))
        verts.append(fun(np.array([t1]), np.array([0.0])))
    v = np.ascontiguousarray(np.concatenate(verts), dtype=np.float64)
    return v, np.concatenate(faces).astype(np.int64)
