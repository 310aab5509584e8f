"""The detection ratios D_L and D_H of paper eq. 59, with their false-alarm probabilities.

Konstantinides et al., IEEE TMM 2009, Section IV.E. For suspect coefficients u' (K
patches), the watermark w of the key under test and the strengths c:

* eq. 55   qu = Q[u' (1 - c w)] / (1 - c w)     (Q of eq. 46, :mod:`.lattice`)
* eq. 58   z  = u' - qu                          (quantisation residual)
* eq. 60   v  = 1 - |z (1 - c)| / |qu c|         (normalised residual, in (0, 1], eq. 75)
* eq. 62   S_F = {(n, m, i): (n, m) in L_F, qu not in P^0}
* eq. 59   D_F = sum_{S_F} |u'| v / sum_{S_F} |u'|          (eq. 61 is the denominator)

over the two bands of :mod:`.bands`. D_F is in (0, 1] (eq. 63) and equals 1 exactly on
an unattacked watermarked object (eq. 70): it is computed as
``1 - sum |u'| (1 - v) / sum |u'|`` so that all-zero residuals give exactly 1.0
whatever the order of summation.

"qu not in P^0" is read as "the lattice was applied", |u' (1 - c w)| >= t_min: for the
other coefficients qu = u' and z = 0 identically, and counting them would push D
towards 1 with no watermark present.

Pfa = P(D_F >= d | H0) given the weights comes from the saddlepoint tail
(:mod:`.tail`, the default) or the paper's Gaussian (:mod:`.gaussian`). An empty S_F
(no coefficient of the band reaches t_min) gives D = nan, sigma = nan, Pfa = 1 and a
count of 0: there is nothing to test, so the detector must not claim a detection.
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from jaxmark.kernel_cache import kernel
from jaxmark.scheme import lattice as _lattice
from jaxmark.scheme.bands import band_masks, check_bands, n_max_from
from jaxmark.scheme.gaussian import gaussian_log_pfa
from jaxmark.scheme.normal import LN10
from jaxmark.scheme.tail import log_tail_saddlepoint

__all__ = ["DetectionStats", "band_ratio", "detection_ratio", "quantization_residuals"]


class DetectionStats(NamedTuple):
    """Result of :func:`detection_ratio` (all float64 / int64 scalars, a pytree).

    d_low, d_high: D_L, D_H (eq. 59), nan for an empty S_F.
    pfa_low, pfa_high: P(D >= d | H0) given the weights (may underflow to 0), by the
      saddlepoint model (default) or the Gaussian one (``pfa_model`` of
      :func:`detection_ratio`).
    log10_pfa_low, log10_pfa_high: log10 of the same, exact far in the tail.
    n_low_used, n_high_used: |S_L|, |S_H| (eq. 62).
    sigma_low, sigma_high: H0 standard deviation of D_F given the weights, the
      paper's v ~ U(0, 1) model (variance 1/12).
    """

    d_low: jax.Array
    d_high: jax.Array
    pfa_low: jax.Array
    pfa_high: jax.Array
    log10_pfa_low: jax.Array
    log10_pfa_high: jax.Array
    n_low_used: jax.Array
    n_high_used: jax.Array
    sigma_low: jax.Array
    sigma_high: jax.Array


def _f64(x):
    return jnp.asarray(x, dtype=jnp.float64)


def _residual_ratio(coeffs, w, c, t_min):
    """|z (1-c)| / |qu c| (= 1 - v), qu, z and the in-lattice mask, broadcast shapes."""
    u = _f64(coeffs)
    c = _f64(c)
    t = _f64(t_min)
    s = 1.0 - c * _f64(w)
    x = u * s
    in_lattice = (jnp.abs(x) >= t) & jnp.isfinite(x)
    qu = _lattice.quantize(x, c, t) / s  # eq. 55
    z = u - qu  # eq. 58
    den = jnp.abs(qu * c)
    ratio = jnp.abs(z * (1.0 - c)) / jnp.where(in_lattice, den, 1.0)
    ratio = jnp.where(in_lattice, ratio, 0.0)
    return ratio, qu, z, in_lattice


@kernel
def quantization_residuals(coeffs, w, c, t_min):
    """qu (eq. 55), z (eq. 58), v (eq. 60) and the mask |u'(1 - c w)| >= t_min.

    Shapes: ``coeffs`` e.g. (K, n_coef); ``w``, ``c``, ``t_min`` broadcastable to it.
    Returns ``(qu, z, v, in_lattice)`` of the broadcast shape; ``v`` is nan where
    ``in_lattice`` is False (there qu = u' and z = 0, and v is not defined).
    """
    ratio, qu, z, in_lattice = _residual_ratio(coeffs, w, c, t_min)
    v = jnp.where(in_lattice, 1.0 - ratio, jnp.nan)
    return qu, z, v, in_lattice


_PFA_MODELS = ("saddlepoint", "gaussian")


def band_ratio(a, ratio, sel):
    """D_F of eq. 59 over the entries ``sel`` (|S_F|, eq. 62) and the paper's H0 sigma.

    ``a`` = |u'|, ``ratio`` = 1 - v (:func:`quantization_residuals`), ``sel`` the
    band's in-lattice mask, all of one shape. Returns ``(count, d, sigma)``; an empty
    S_F gives d = sigma = nan. Pure JAX and differentiable in ``a`` and ``ratio``
    (the tuner's :func:`jaxmark.tune.analysis.detection_value` is this function).
    """
    count = jnp.sum(sel).astype(jnp.int64)
    s1 = jnp.sum(jnp.where(sel, a, 0.0))
    s_num = jnp.sum(jnp.where(sel, a * ratio, 0.0))
    s2 = jnp.sum(jnp.where(sel, a * a, 0.0))
    ok = count > 0
    safe = jnp.where(ok, s1, 1.0)
    d = jnp.where(ok, 1.0 - s_num / safe, jnp.nan)
    sigma = jnp.where(ok, jnp.sqrt(s2 / 12.0) / safe, jnp.nan)
    return count, d, sigma


def _band_stats(a, ratio, sel, c, mean, pfa_model):
    """One band, entries already restricted to the band: (K, n_band) arrays."""
    count, d, sigma = band_ratio(a, ratio, sel)
    ok = count > 0
    dd = jnp.where(ok, d, 1.0)
    if pfa_model == "gaussian":
        log_pfa = gaussian_log_pfa(dd, jnp.where(ok, sigma, 1.0), mean)
    else:
        log_pfa = log_tail_saddlepoint(dd, a, sel, c)
    log_pfa = jnp.where(ok, log_pfa, 0.0)
    return d, jnp.exp(log_pfa), log_pfa / LN10, count, sigma


@functools.partial(kernel, static_argnames=("n_low", "n_high", "pfa_model"))
def _detection_ratio(coeffs, w, c, t_min, mean, cap, *, n_low, n_high, pfa_model):
    n_max = n_max_from(coeffs.shape[-1])
    low, high = band_masks(n_max, n_low, n_high)
    ratio, _, _, in_lattice = _residual_ratio(coeffs, w, c, t_min)
    a = jnp.minimum(jnp.abs(_f64(coeffs)), _f64(cap))
    ratio = jnp.broadcast_to(ratio, a.shape)
    in_lattice = jnp.broadcast_to(in_lattice, a.shape)
    cb = jnp.broadcast_to(_f64(c), a.shape)
    out = []
    for band in (low, high):
        idx = np.nonzero(band)[0]  # static: the band's columns only
        out.append(
            _band_stats(a[:, idx], ratio[:, idx], in_lattice[:, idx], cb[:, idx], mean, pfa_model)
        )
    (dl, pl, lpl, nl, sl), (dh, ph, lph, nh, sh) = out
    return DetectionStats(dl, dh, pl, ph, lpl, lph, nl, nh, sl, sh)


def detection_ratio(
    coeffs,
    w,
    c,
    t_min,
    n_low: int,
    n_high: int,
    *,
    mean=0.5,
    pfa_model: str = "saddlepoint",
    weight_cap=float("inf"),
) -> DetectionStats:
    """D_L and D_H of eq. 59 with their H0 false-alarm probabilities.

    Args:
      coeffs: suspect coefficients u', shape (K, n_coef), n_coef = (n_max+1)^2.
      w: watermark of the key under test, shape (K, n_coef) (its n+m odd and
        (0, 0) entries are ignored).
      c: strengths in (0, 1), scalar, (n_coef,) or (K, n_coef).
      t_min: threshold > 0 (scalar or broadcastable).
      n_low, n_high: band limits N_L, N_H (static ints, 1 <= N_L <= N_H <= n_max).
      mean: H0 mean of D for the Gaussian model (1/2 in the paper, eq. 84);
        the saddlepoint model does not use it (its mean is that of the v model).
      pfa_model: how Pfa = P(D >= d | H0) is computed given the weights |u'|
        over S_F. ``"saddlepoint"`` (default): :func:`log_tail_saddlepoint`,
        the v_i independent with the in-cell model of :func:`h0_v_moments`
        for each coefficient's own c (accurate in relative terms from the
        bulk to far below 1e-300; the Gaussian overstates small Pfa: 1.2x to
        4x at 1e-3, by hundreds of decades near d = 1). ``"gaussian"``: the
        paper's CLT model Phi(-(d - mean) / sigma) (App. C, the behaviour before).
      weight_cap: each vote's weight is min(|u'|, weight_cap) (inf: the paper's
        |u'|; a lattice ceiling's U1, :func:`jaxmark.scheme.companding.weight_cap`).

    Returns:
      :class:`DetectionStats` of scalars. Empty band: d = nan, pfa = 1, count 0.
      d = 1 (unattacked, eq. 70) has Pfa 0 (log10 -inf) in the saddlepoint
      model (D <= 1 and P(D = 1) = 0). ``sigma_*`` is the paper's
      sqrt(sum a^2 / 12) / sum a in both models (the threshold of
      :func:`threshold_for_pfa` and of the tuner build on it); the exact-model
      value is ``detection_sigma(a, mask, c)``.
    """
    coeffs = _f64(coeffs)
    if coeffs.ndim != 2:
        raise ValueError(f"coeffs must be (K, n_coef), got shape {coeffs.shape}")
    check_bands(n_low, n_high, n_max_from(coeffs.shape[-1]))
    if pfa_model not in _PFA_MODELS:
        raise ValueError(f"pfa_model must be one of {_PFA_MODELS}, got {pfa_model!r}")
    return _detection_ratio(
        coeffs, w, c, t_min, mean, weight_cap,
        n_low=int(n_low), n_high=int(n_high), pfa_model=pfa_model,
    )  # fmt: skip
