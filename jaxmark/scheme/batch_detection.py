"""D_L and D_H of many watermark sequences against the same patches, in one jitted call.

The H0 protocol tests thousands to millions of sequences (:mod:`.h0_sequences`)
against one mesh's coefficients. The kernel blocks over the sequences with
``jax.lax.map``, touches only the entries that can be in S_F, and needs no log or exp
per (sequence, entry): x = |u'| (1 - c w) spans exactly one lattice cell in log scale,
so each entry has two possible cells, precomputed once. It agrees with
:func:`jaxmark.scheme.detection_ratio.detection_ratio` to round-off.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np

from jaxmark.kernel_cache import kernel
from jaxmark.scheme import lattice as _lattice
from jaxmark.scheme.bands import band_masks, check_bands, n_max_from
from jaxmark.scheme.h0_sequences import (
    SEQUENCE_STEP,
    RandomWatermarks,
    bits_to_w,
    entry_offsets,
    mix64,
)

__all__ = ["batch_detection_ratio"]


def _f64(x):
    return jnp.asarray(x, dtype=jnp.float64)


_CHUNK = 16  # entries per inner-loop step of the batch kernel (unrolled)


def _entry_constants(coeffs, c, t_min, low, high, cap):
    """Per band entry e the constants of the batch kernel, compacted to S_F candidates.

    With a = |u'_e| and s = 1 - c w, x = a s runs over [a(1-c), a(1+c)], exactly
    one cell's width in log scale (L = log((1+c)/(1-c))), so x lies in cell
    j0 = lattice_index(a(1-c)) or j0 + 1 and only the two edges D0 = d^{j0},
    D1 = d^{j0+1} are needed: in the cell with upper edge D, q = (1 - c) D and
    a (1 - v) = a |x - q| / (c D) = |x P - Qc| with P = a / (c D) and
    Qc = a (1 - c) / c (eq. 60 rewritten with z s = x - q and qu c = c q / s).
    When j0 = 0, D0 = t_min and x < D0 is exactly the case x < t_min that the
    mask m = (x >= t_min) removes from S_F (eq. 62).

    Entries with a (1 + c) < t_min can never reach t_min for any w in [-1, 1]
    and are never in S_F: they are moved to the end (stable sort) and the
    kernel stops after ``n_candidates`` entries (rounded up to a chunk), so its
    work is proportional to the possible size of S_F, not to K * n_coef.

    A vote's weight is g = min(a, cap) (``weight_cap`` of :func:`batch_detection_ratio`):
    P and Qc are scaled by g / a, so that |x P - Qc| is g (1 - v), and the
    denominator sums g.

    Returns (consts, n_candidates): consts is a tuple of (E_pad,) arrays
    (a, c, t, D0, P0, P1, Qc, is_low as 0/1, patch, flat, g) with padding entries
    that have a = 0 (never in S_F).
    """
    k, n_coef = coeffs.shape
    idx = np.concatenate([np.nonzero(low)[0], np.nonzero(high)[0]])
    patch = np.repeat(np.arange(k), idx.size)
    flat = np.tile(idx, k)
    in_low = np.tile(np.concatenate([np.ones(low.sum(), bool), np.zeros(high.sum(), bool)]), k)
    n_entries = patch.size
    a = jnp.abs(coeffs)[patch, flat]
    cb = jnp.broadcast_to(_f64(c), (k, n_coef))[patch, flat]
    tb = jnp.broadcast_to(_f64(t_min), (k, n_coef))[patch, flat]
    candidate = (a * (1.0 + cb) >= tb) & jnp.isfinite(a)
    order = jnp.argsort(~candidate, stable=True)
    n_candidates = jnp.sum(candidate)
    a, cb, tb = a[order], cb[order], tb[order]
    j0 = _lattice.lattice_index(a * (1.0 - cb), cb, tb)
    d0 = _lattice.cell_edge(j0, cb, tb)
    d1 = _lattice.cell_edge(j0 + 1, cb, tb)
    g = jnp.minimum(a, _f64(cap))
    p0 = g / (cb * d0)
    p1 = g / (cb * d1)
    qc = g * (1.0 - cb) / cb
    lo = jnp.asarray(in_low, jnp.float64)[order]
    pt = jnp.asarray(patch)[order]
    fl = jnp.asarray(flat)[order]
    pad = -n_entries % _CHUNK

    def padded(x, fill):
        return jnp.concatenate([x, jnp.full((pad,), fill, x.dtype)])

    consts = (
        padded(jnp.where(candidate[order], a, 0.0), 0.0),
        padded(cb, 0.5),
        padded(tb, 1.0),
        padded(d0, 1.0),
        padded(p0, 0.0),
        padded(p1, 0.0),
        padded(qc, 0.0),
        padded(lo, 0.0),
        padded(pt, 0),
        padded(fl, 0),
        padded(jnp.where(candidate[order], g, 0.0), 0.0),
    )
    return consts, n_candidates


def _block_kernel(consts, n_candidates, w_rows, block_size):
    """D_L, D_H of one block of sequences.

    ``w_rows(patch, flat, start)`` returns the watermark of the block's
    sequences at the given entries as a (len(patch), block_size) array. The
    loop runs over chunks of ``_CHUNK`` entries up to ``n_candidates``; the
    watermark tile is materialised once per chunk (optimization_barrier) so
    that the four accumulators do not each recompute it.
    """
    n_chunks = (n_candidates + _CHUNK - 1) // _CHUNK

    def body(k, carry):
        nl, dl, nh, dh = carry
        a, c, t, d0, p0, p1, qc, lo, pt, fl, g = (
            jax.lax.dynamic_slice_in_dim(x, k * _CHUNK, _CHUNK) for x in consts
        )
        w = jax.lax.optimization_barrier(w_rows(pt, fl, k * _CHUNK))
        for e in range(_CHUNK):
            x = a[e] * (1.0 - c[e] * w[e])
            m = x >= t[e]
            y = jnp.where(m, jnp.abs(x * jnp.where(x >= d0[e], p1[e], p0[e]) - qc[e]), 0.0)
            den = jnp.where(m, g[e], 0.0)
            hi = 1.0 - lo[e]
            nl, dl = nl + y * lo[e], dl + den * lo[e]
            nh, dh = nh + y * hi, dh + den * hi
        return nl, dl, nh, dh

    zero = jnp.zeros(block_size)
    nl, dl, nh, dh = jax.lax.fori_loop(0, n_chunks, body, (zero, zero, zero, zero))
    out = []
    for num, den in ((nl, dl), (nh, dh)):
        ok = den > 0
        out.append(jnp.where(ok, 1.0 - num / jnp.where(ok, den, 1.0), jnp.nan))
    return out[0], out[1]


@functools.partial(kernel, static_argnames=("n_low", "n_high", "block_size", "n_seq"))
def _batch_random(coeffs, seed, c, t_min, cap, *, n_low, n_high, block_size, n_seq):
    k, n_coef = coeffs.shape
    low, high = band_masks(n_max_from(n_coef), n_low, n_high)
    consts, n_cand = _entry_constants(coeffs, c, t_min, low, high, cap)
    offsets = entry_offsets(seed, consts[8], consts[9])
    n_blocks = -(-n_seq // block_size)

    def one(ib):
        b = ib.astype(jnp.uint64) * np.uint64(block_size) + jnp.arange(block_size, dtype=jnp.uint64)
        bstate = b * SEQUENCE_STEP

        def w_rows(pt, fl, start):
            off = jax.lax.dynamic_slice_in_dim(offsets, start, _CHUNK)
            return bits_to_w(mix64(off[:, None] + bstate[None, :]))

        return _block_kernel(consts, n_cand, w_rows, block_size)

    dl, dh = jax.lax.map(one, jnp.arange(n_blocks, dtype=jnp.int64))
    return dl.reshape(-1)[:n_seq], dh.reshape(-1)[:n_seq]


@functools.partial(kernel, static_argnames=("n_low", "n_high", "block_size"))
def _batch_array(coeffs, w_batch, c, t_min, cap, *, n_low, n_high, block_size):
    k, n_coef = coeffs.shape
    n_seq = w_batch.shape[0]
    low, high = band_masks(n_max_from(n_coef), n_low, n_high)
    consts, n_cand = _entry_constants(coeffs, c, t_min, low, high, cap)
    n_blocks = -(-n_seq // block_size)
    pad = n_blocks * block_size - n_seq
    wb = jnp.pad(w_batch, ((0, pad), (0, 0), (0, 0)))

    def one(ib):
        blk = jax.lax.dynamic_slice_in_dim(wb, ib * block_size, block_size, axis=0)

        def w_rows(pt, fl, start):
            return blk[:, pt, fl].T

        return _block_kernel(consts, n_cand, w_rows, block_size)

    dl, dh = jax.lax.map(one, jnp.arange(n_blocks, dtype=jnp.int64))
    return dl.reshape(-1)[:n_seq], dh.reshape(-1)[:n_seq]


def batch_detection_ratio(
    coeffs, w_batch, c, t_min, n_low: int, n_high: int, *, block_size=4096, weight_cap=float("inf")
):
    """D_L and D_H (eq. 59) of B watermark sequences against the same K patches.

    One jitted call; the B sequences are processed ``block_size`` at a time with
    ``jax.lax.map`` (memory O(block_size), apart from an input array), and only
    the entries that can be in S_F are touched: those of the two bands with
    |u'| (1 + c) >= t_min (the others are below t_min for every w). For each
    such entry the two cells it can fall in are precomputed (see
    ``_entry_constants``), so the work per sequence and entry is one hash (for
    a :class:`RandomWatermarks`) and a few multiply-adds, no log or exp.

    Args:
      coeffs: suspect coefficients u', (K, n_coef).
      w_batch: (B, K, n_coef) array of watermarks, or a :class:`RandomWatermarks`
        from :func:`random_watermarks` (generated inside the computation).
      c, t_min: as in :func:`detection_ratio` (scalar, (n_coef,) or (K, n_coef)).
      n_low, n_high: band limits (static ints).
      block_size: sequences per block (static).
      weight_cap: as in :func:`detection_ratio` (votes weighed by min(|u'|, cap)).

    Returns:
      (d_low, d_high), each float64 (B,); nan where the band's S_F is empty.
      Equal to :func:`detection_ratio` per sequence up to round-off (about 1e-14).
    """
    coeffs = _f64(coeffs)
    if coeffs.ndim != 2:
        raise ValueError(f"coeffs must be (K, n_coef), got shape {coeffs.shape}")
    k, n_coef = coeffs.shape
    n_max = n_max_from(n_coef)
    check_bands(n_low, n_high, n_max)
    if isinstance(block_size, bool) or not isinstance(block_size, (int, np.integer)):
        raise TypeError("block_size must be an int")
    if block_size < 1:
        raise ValueError("block_size must be >= 1")
    kw = dict(n_low=int(n_low), n_high=int(n_high))
    if isinstance(w_batch, RandomWatermarks):
        if (w_batch.n_patches, w_batch.n_max) != (k, n_max):
            raise ValueError(
                f"RandomWatermarks is for K={w_batch.n_patches}, n_max={w_batch.n_max}; "
                f"coeffs has K={k}, n_max={n_max}"
            )
        bs = int(min(block_size, w_batch.n_sequences))
        return _batch_random(
            coeffs, w_batch.seed, c, t_min, weight_cap, block_size=bs,
            n_seq=w_batch.n_sequences, **kw,
        )  # fmt: skip
    w_batch = _f64(w_batch)
    if w_batch.ndim != 3 or w_batch.shape[1:] != (k, n_coef):
        raise ValueError(f"w_batch must be (B, {k}, {n_coef}), got shape {w_batch.shape}")
    bs = int(max(1, min(block_size, w_batch.shape[0])))
    return _batch_array(coeffs, w_batch, c, t_min, weight_cap, block_size=bs, **kw)
