"""The vertex-norm histogram of Cho et al. (steps 1-5 of :mod:`jaxmark.baselines.cho2007`):
the centre, the bins, the normalisation of the norms in a bin, the histogram mapping
x -> x^k (I) or sign(y) |y|^k (II), the search for each bin's k and the new positions."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

if TYPE_CHECKING:
    from jaxmark.baselines.cho_params import ChoParams

__all__ = [
    "Bins",
    "apply_k",
    "bin_statistic",
    "map_norms",
    "mapped_statistic",
    "meets_target",
    "norm_bins",
    "normalised",
    "search_k",
    "surface_centre",
]


def surface_centre(vertices: np.ndarray, faces: np.ndarray, ref: np.ndarray, kind: str):
    """The centre of the norms: the area-weighted surface centroid, or for ``kind =
    "vertex"`` (or a surface of no area) the mean of the referenced vertices."""
    if kind == "vertex":
        return vertices[ref].mean(axis=0)
    a = vertices[faces[:, 0]]
    u = vertices[faces[:, 1]] - a
    w = vertices[faces[:, 2]] - a
    cx = u[:, 1] * w[:, 2] - u[:, 2] * w[:, 1]
    cy = u[:, 2] * w[:, 0] - u[:, 0] * w[:, 2]
    cz = u[:, 0] * w[:, 1] - u[:, 1] * w[:, 0]
    area = np.sqrt(cx * cx + cy * cy + cz * cz)  # twice the face areas
    total = area.sum()
    if not total > 0:
        return vertices[ref].mean(axis=0)
    return (area @ (3.0 * a + u + w)) / (3.0 * total)  # area-weighted face barycentres


class Bins(NamedTuple):
    centre: np.ndarray  # (3,)
    offset: np.ndarray  # (r, 3) v - c for the referenced vertices
    rho: np.ndarray  # (r,)
    index: np.ndarray  # (r,) bin of each referenced vertex, -1 for none
    lo: np.ndarray  # (N,) lower edge of each bin
    width: float
    counts: np.ndarray  # (N,) vertices per bin


def norm_bins(vertices: np.ndarray, faces: np.ndarray, ref: np.ndarray, p: ChoParams) -> Bins:
    c = surface_centre(vertices, faces, ref, p.centre)
    offset = vertices[ref] - c
    rho = np.sqrt(np.einsum("ij,ij->i", offset, offset))
    rmin, rmax = float(rho.min()), float(rho.max())
    n = p.n_bits
    if not rmax > rmin or not math.isfinite(rmax - rmin):
        raise ValueError("all vertex norms are equal: the norm histogram has no bins")
    width = (rmax - rmin) / n
    index = np.floor((rho - rmin) / width).astype(np.int64)
    np.clip(index, 0, n - 1, out=index)
    index[(rho <= rmin) | (rho >= rmax)] = -1
    lo = rmin + width * np.arange(n, dtype=np.float64)
    counts = np.bincount(index[index >= 0], minlength=n)
    return Bins(c, offset, rho, index, lo, width, counts)


def normalised(b: Bins, sel: np.ndarray) -> np.ndarray:
    """x in [0, 1] for the vertices ``sel`` (which must lie in bins)."""
    x = (b.rho[sel] - b.lo[b.index[sel]]) / b.width
    return np.clip(x, 0.0, 1.0)


def mapped_statistic(x: np.ndarray, k: np.ndarray, method: str) -> np.ndarray:
    """Per-vertex contribution to the bin statistic after mapping with per-vertex k."""
    if method == "mean":
        return x**k
    y = np.abs(2.0 * x - 1.0)
    return y ** (2.0 * k)  # (sign(y)|y|^k)^2


def map_norms(x: np.ndarray, k: np.ndarray, method: str) -> np.ndarray:
    if method == "mean":
        return x**k
    y = 2.0 * x - 1.0
    return 0.5 * (np.sign(y) * np.abs(y) ** k + 1.0)


def bin_statistic(b: Bins, method: str) -> np.ndarray:
    """Mean (I) or second moment of ``2x - 1`` (II) per bin; NaN for empty bins."""
    sel = np.flatnonzero(b.index >= 0)
    x = normalised(b, sel)
    contrib = mapped_statistic(x, np.ones_like(x), method)
    sums = np.bincount(b.index[sel], weights=contrib, minlength=len(b.lo))
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(b.counts > 0, sums / np.maximum(b.counts, 1), np.nan)


def meets_target(stat: np.ndarray, bits: np.ndarray, p: ChoParams) -> np.ndarray:
    c = p.neutral
    up = stat >= c + p.alpha
    down = stat <= c - p.alpha
    return np.where(bits == 1, up, down)


def search_k(b: Bins, bits: np.ndarray, active: np.ndarray, p: ChoParams):
    """The paper's k for every active bin: first step j with the target met.

    k_j = 1 - j delta_k (bit 1, j < 1/delta_k) or 1 + j delta_k (bit 0), j <= max_iter.
    The mapped statistic is non-increasing in k, so "target met at step j" is monotone
    in j and a bisection over j returns exactly the first such step. Returns
    ``(k (N,), reached (N,))``; bins not active keep k = 1.
    """
    n = len(b.lo)
    sign = np.where(bits == 1, -1.0, 1.0)
    j_max = np.full(n, p.max_iter, dtype=np.int64)
    j_max[bits == 1] = min(p.max_iter, math.floor((1.0 - 1e-9) / p.delta_k))
    target = np.where(bits == 1, p.neutral + p.alpha, p.neutral - p.alpha)
    sel = np.flatnonzero((b.index >= 0) & active[np.maximum(b.index, 0)])
    x = normalised(b, sel)
    idx = b.index[sel]
    cnt = np.maximum(b.counts, 1)

    def met(j: np.ndarray) -> np.ndarray:
        k = 1.0 + sign * j * p.delta_k
        s = np.bincount(idx, weights=mapped_statistic(x, k[idx], p.method), minlength=n) / cnt
        return np.where(bits == 1, s >= target, s <= target)

    lo = np.zeros(n, dtype=np.int64)  # target not met at lo (active bins fail at j = 0)
    hi = j_max.copy()
    reached = met(hi) & active
    while True:
        open_ = active & reached & (hi - lo > 1)
        if not open_.any():
            break
        mid = (lo + hi) // 2
        ok = met(mid)
        hi = np.where(open_ & ok, mid, hi)
        lo = np.where(open_ & ~ok, mid, lo)
    k = np.where(active, 1.0 + sign * hi * p.delta_k, 1.0)
    return k, reached | ~active


def apply_k(b: Bins, k: np.ndarray, p: ChoParams) -> np.ndarray:
    """New positions (r, 3) of the referenced vertices after mapping with per-bin k."""
    sel = np.flatnonzero((b.index >= 0) & (k[np.maximum(b.index, 0)] != 1.0))
    out = b.centre + b.offset
    if len(sel) == 0:
        return out
    x_new = map_norms(normalised(b, sel), k[b.index[sel]], p.method)
    rho_new = b.lo[b.index[sel]] + b.width * x_new
    out[sel] = b.centre + b.offset[sel] * (rho_new / b.rho[sel])[:, None]
    return out
