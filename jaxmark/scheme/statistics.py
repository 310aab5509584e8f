"""Blind detection statistics (paper eqs 54-71, Appendices A and C).

Konstantinides et al., IEEE TMM 2009, Section IV.E. For suspect coefficients
u' (K patches), the watermark w of the key under test and the strengths c:

* eq. 55   qu = Q[u' (1 - c w)] / (1 - c w)     (Q of eq. 46, :mod:`.lattice`)
* eq. 58   z  = u' - qu                          (quantisation residual)
* eq. 60   v  = 1 - |z (1 - c)| / |qu c|         (normalised residual, in (0, 1], eq. 75)
* eq. 62   S_F = {(n, m, i): (n, m) in L_F, qu not in P^0}
* eq. 59   D_F = sum_{S_F} |u'| v / sum_{S_F} |u'|          (eq. 61 is the denominator)

with two degree bands F: L_L = {1 <= n <= n_low} (eq. 40) and L_H =
{n_low < n <= n_high} (eq. 41), n + m even only (mirror symmetry), (0, 0) never.
D_F is in (0, 1] (eq. 63) and equals 1 exactly on an unattacked watermarked
object (eq. 70): it is computed as ``1 - sum |u'| (1 - v) / sum |u'|`` so that
all-zero residuals give exactly 1.0 whatever the order of summation.

"qu not in P^0" is read as "the lattice was applied", |u' (1 - c w)| >= t_min:
for the other coefficients qu = u' and z = 0 identically, and counting them
(those with |u'| >= t_min > |u' (1 - c w)|) would push D towards 1 with no
watermark present.

False-alarm probability (eq. 68) under H0: Appendix C takes the v as i.i.d.
U(0, 1) (eq. 83), so, conditionally on the weights |u'|, D_F has mean 1/2
(eq. 84) and variance sigma_F^2 = sum |u'|^2 / (12 (sum |u'|)^2); by the CLT
(Fig. 8) Pfa(T) = P(D_F >= T | H0) = Phi(-(T - 1/2) / sigma_F). Everything is
in log space (:func:`log_ndtr`, which is ``jax.scipy.special.log_ndtr`` with a
longer tail series) and log10 Pfa is returned, so values far below 1e-308 stay
exact (D = 1 with sigma = 0.025 gives Pfa = Phi(-20), about 3e-89; sigma = 0.01
gives about 1e-545).

Known limitation of the U(0, 1) model (measured, see :func:`h0_v_moments`):
the cell [d^{j-1}, d^j) is NOT symmetric about q^j (the part below q^j is
(1 - c)/(1 + c) times the part above), so under H0 E[v] = 1/2 + c/2 + O(c^2)
and Var[v] = 1/12 - O(c): for c = 0.01 the H0 mean of D is about 0.505, not
0.5. The Gaussian functions follow the paper (mean 1/2, variance 1/12) by
default; ``mean`` arguments let callers use the corrected value.

The CLT itself is the larger error in the tail: D is a weighted mean of
bounded variables, a few weights dominate, and its tail is much lighter than
the Gaussian one (measured on a real mesh: 0.00046 of 1e5 random watermarks
above the Gaussian threshold for Pfa 1e-3; at D = 0.999 with 100 weights the
Gaussian is off by hundreds of orders of magnitude). :func:`detection_ratio`
therefore states Pfa by default with :func:`log_tail_saddlepoint`: the v_i
independent with x uniform in its cell, i.e. v with density 1/(1+a) on
(0, 1-a] and 2/(1+a) on (1-a, 1], a = (1-c)/(1+c) (c per coefficient), whose
cumulant generating function is elementary, and the Lugannani-Rice
saddlepoint formula for the weighted sum, evaluated in log space. With 20 and
80 weights spread over two decades it is within 2.5% of Monte Carlo (2e6
draws) at 1e-1 .. 1e-4, where the Gaussian (exact mean and variance) states
+24% .. +340% at 1e-3 and +60% .. 17x at 1e-4, and within 1% of importance
sampling down to 1e-100; near D = 1, where the exact tail is a simplex volume,
it is within ~1/(12 n) relative (0.1% at 1e-258 with n = 100).
:func:`threshold_for_pfa_saddlepoint` inverts it.

Empty S_F (no coefficient of the band reaches t_min): D = nan, sigma = nan,
Pfa = 1 (log10 Pfa = 0) and the count is 0. There is nothing to test, so the
detector must not claim a detection.

Batch detection for the H0 protocol of Sec. V (1000 keys per patch group, and
more): :func:`batch_detection_ratio` evaluates D_L and D_H for B watermark
sequences in one jitted call, blocking over B with ``jax.lax.map``; with a
:class:`RandomWatermarks` (from :func:`random_watermarks`) the sequences are
generated inside the computation, block by block and only at the entries that
can be in S_F, so B x K x n_coef numbers never exist at once. The kernel
needs no log or exp per (sequence, entry): x = |u'| (1 - c w) spans exactly one
cell in log scale, so each entry has two possible cells, precomputed once
(see ``_entry_constants``). It agrees with :func:`detection_ratio` to ~1e-14.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jax.scipy.special import log_ndtr as _jax_log_ndtr
from jax.scipy.special import ndtri

from jaxmark.scheme import keys as _keys
from jaxmark.scheme import lattice as _lattice

__all__ = [
    "DetectionStats",
    "GaussianEER",
    "ROC",
    "RandomWatermarks",
    "quantization_residuals",
    "log_ndtr",
    "band_masks",
    "detection_ratio",
    "detection_sigma",
    "false_alarm_probability",
    "log10_false_alarm_probability",
    "threshold_for_pfa",
    "threshold_for_log10_pfa",
    "log_tail_saddlepoint",
    "threshold_for_pfa_saddlepoint",
    "h0_v_moments",
    "gaussian_eer",
    "gaussian_eer_threshold",
    "empirical_roc",
    "empirical_eer",
    "random_watermarks",
    "batch_detection_ratio",
]

_LN10 = math.log(10.0)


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


class GaussianEER(NamedTuple):
    """Equal error rate of two Gaussian fits: ``log10_eer`` and ``eer`` (float64)."""

    log10_eer: jax.Array
    eer: jax.Array


class ROC(NamedTuple):
    """Empirical ROC: ``thresholds`` (n0 + n1 + 2,), ``pfa`` = P(D0 >= T), ``pfr`` = P(D1 < T)."""

    thresholds: jax.Array
    pfa: jax.Array
    pfr: jax.Array


# ---------------------------------------------------------------------------
# Layout
# ---------------------------------------------------------------------------


def _n_max_from(n_coef: int) -> int:
    n_max = math.isqrt(int(n_coef)) - 1
    if (n_max + 1) ** 2 != n_coef:
        raise ValueError(f"last axis must have (n_max+1)^2 entries, got {n_coef}")
    return n_max


def _check_bands(n_low, n_high, n_max):
    for name, val in (("n_low", n_low), ("n_high", n_high)):
        if isinstance(val, bool) or not isinstance(val, (int, np.integer)):
            raise TypeError(f"{name} must be an int")
    if not 1 <= n_low <= n_high <= n_max:
        raise ValueError(
            f"need 1 <= n_low <= n_high <= n_max, got n_low={n_low}, n_high={n_high}, n_max={n_max}"
        )


def band_masks(n_max: int, n_low: int, n_high: int) -> tuple[np.ndarray, np.ndarray]:
    """Boolean (n_coef,) masks of L_L and L_H (eqs 40-41) restricted to n + m even.

    L_L: 1 <= n <= n_low; L_H: n_low < n <= n_high. (0, 0) is in neither.
    """
    _check_bands(n_low, n_high, n_max)
    n, _ = _keys.degree_order(n_max)
    used = _keys.watermark_mask(n_max)
    return used & (n <= n_low), used & (n > n_low) & (n <= n_high)


# ---------------------------------------------------------------------------
# Residuals and the detection ratio
# ---------------------------------------------------------------------------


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


@jax.jit
def quantization_residuals(coeffs, w, c, t_min):
    """qu (eq. 55), z (eq. 58), v (eq. 60) and the mask |u'(1 - c w)| >= t_min.

    Shapes: ``coeffs`` e.g. (K, n_coef); ``w``, ``c``, ``t_min`` broadcastable to it.
    Returns ``(qu, z, v, in_lattice)`` of the broadcast shape; ``v`` is nan where
    ``in_lattice`` is False (there qu = u' and z = 0, and v is not defined).
    """
    ratio, qu, z, in_lattice = _residual_ratio(coeffs, w, c, t_min)
    v = jnp.where(in_lattice, 1.0 - ratio, jnp.nan)
    return qu, z, v, in_lattice


def detection_sigma(weights, mask=None, c=None):
    """H0 standard deviation of D_F: sqrt(sum w^2 / 12) / sum w over ``mask`` (App. C).

    ``weights`` = |u'| of any shape, reduced over all axes; nan if the mask is empty.
    With ``c`` (strengths, scalar or broadcastable) the exact variance of the
    in-cell model is used instead of 1/12: sqrt(sum w^2 Var v(c)) / sum w,
    Var v from :func:`h0_v_moments` (0.08174 for c = 0.01).
    """
    a = jnp.abs(_f64(weights))
    if mask is not None:
        a = jnp.where(mask, a, 0.0)
    s1 = jnp.sum(a)
    if c is None:
        s2 = jnp.sum(a * a) / 12.0
    else:
        s2 = jnp.sum(a * a * jnp.broadcast_to(h0_v_moments(c)[1], a.shape))
    return jnp.where(s1 > 0, jnp.sqrt(s2) / jnp.where(s1 > 0, s1, 1.0), jnp.nan)


# (-1)^k (2k-1)!! for k = 0..12: the asymptotic series of the Mills ratio.
_MILLS = [(-1.0) ** k * math.prod(range(1, 2 * k, 2)) for k in range(13)]


def log_ndtr(x):
    """ln Phi(x), float64, accurate to ~1e-15 relative for every x.

    ``jax.scipy.special.log_ndtr`` (same semantics as ``scipy.special.log_ndtr``)
    is used for x >= -19; below (its 3-term series for x <= -20 is off by up to
    4e-9 absolute), ln Phi(x) = -x^2/2 - ln(-x) - ln(2 pi)/2 + ln R(x) with the
    Mills-ratio series R = sum_k (-1)^k (2k-1)!! x^(-2k), 13 terms (remainder
    below 1e-19 for x <= -19).
    """
    x = _f64(x)
    t = jnp.maximum(-x, 19.0)
    inv = 1.0 / (t * t)
    r = jnp.zeros_like(t)
    for coef in reversed(_MILLS):
        r = r * inv + coef
    tail = -0.5 * t * t - jnp.log(t) - 0.5 * math.log(2.0 * math.pi) + jnp.log(r)
    return jnp.where(x < -19.0, tail, _jax_log_ndtr(jnp.maximum(x, -19.0)))


def _log_pfa(d, sigma, mean):
    """ln P(D >= d | H0) = log_ndtr(-(d - mean) / sigma)."""
    return log_ndtr(-(_f64(d) - mean) / _f64(sigma))


@jax.jit
def false_alarm_probability(d, sigma, mean=0.5):
    """Pfa = P(D >= d | H0) = Phi(-(d - mean) / sigma) (eq. 68, Gaussian H0). Broadcasts."""
    return jnp.exp(_log_pfa(d, sigma, mean))


@jax.jit
def log10_false_alarm_probability(d, sigma, mean=0.5):
    """log10 Pfa, via log_ndtr: exact (relative 1e-15) down to 1e-300 and far below."""
    return _log_pfa(d, sigma, mean) / _LN10


# ---------------------------------------------------------------------------
# Saddlepoint H0 tail (exact CGF of the in-cell v model, Lugannani-Rice)
# ---------------------------------------------------------------------------

_SP_ORDER = 22  # highest power of the series of K(s) - s m about s = 0
_SP_SWITCH = 2.0  # |s| <= this: the series; beyond: the closed forms
_SP_NEWTON = 24  # safeguarded Newton steps for t(d) (10 suffice in all cases tried)
_SP_BISECT = 110  # bisection steps on asinh(t) for a threshold
_SP_WINDOW = 1e-5  # |z| below this: Edgeworth (normal + skewness, kurtosis) at the mean
_SP_TMAX = 2.0**55  # |t| / n_used never beyond: 1 - d and d below 2^-55 are not floats near 1
_HALF_LOG_2PI = 0.5 * math.log(2.0 * math.pi)


def _v_constants(c):
    """Per entry: a, b = 1 - a, ln(1 + a), m = E v and the series coefficients mu_k / k!.

    v has density 1/(1+a) on (0, b] and 2/(1+a) on (b, 1] (see
    :func:`h0_v_moments`), so E (v - m)^k = [2 (1-m)^(k+1) - (b-m)^(k+1)
    - (-m)^(k+1)] / ((k+1)(1+a)) and m = (2 - b^2) / (2 (2 - b)). Returns the
    coefficients stacked on a last axis of length ``_SP_ORDER - 1`` (k = 2..22).
    """
    c = _f64(c)
    a = (1.0 - c) / (1.0 + c)
    b = 2.0 * c / (1.0 + c)
    l1a = math.log(2.0) - jnp.log1p(c)  # ln(1 + a) = ln(2 / (1 + c))
    m = (2.0 - b * b) / (2.0 * (2.0 - b))
    coefs = []
    for k in range(2, _SP_ORDER + 1):
        num = 2.0 * (1.0 - m) ** (k + 1) - (b - m) ** (k + 1) - (-m) ** (k + 1)
        coefs.append(num / ((1.0 + a) * float(math.factorial(k + 1))))
    return a, b, l1a, m, jnp.stack(coefs, axis=-1)


def _cgf_terms(s, a, b, l1a, m, coef):
    """The CGF K(s) = ln E e^{s v} of one v, in pieces that keep their precision.

    Returns (ref, kc, dk, k2): K(s) = kc + s ref, K'(s) = dk + ref, K''(s) = k2,
    with ref = m for |s| <= 2 (series of ln E e^{s(v-m)} = ln(1 + sum_k mu_k s^k / k!),
    22 terms, remainder below 1e-19), ref = 1 for s > 2 and ref = 0 for s < -2.
    Closed form: E e^{s v} = [2 (e^s - 1) - (e^{sb} - 1)] / (s (1 + a)), i.e.
    K(s) = s + ln(2 - e^{-sa} - e^{-s}) - ln s - ln(1+a) (s > 0) and
    K(s) = ln(1 - 2 e^{s} + e^{sb}) - ln(-s) - ln(1+a) (s < 0), both free of
    overflow and cancellation for |s| >= 2.
    """
    # series, |s| <= 2: p, p', p''/2 of sum_{k>=2} coef_k s^k by Horner
    ss = jnp.clip(s, -_SP_SWITCH, _SP_SWITCH)
    p = jnp.broadcast_to(coef[..., -1], ss.shape)
    dp = jnp.zeros_like(ss)
    hp = jnp.zeros_like(ss)
    for k in range(_SP_ORDER - 1, -1, -1):
        hp = hp * ss + dp
        dp = dp * ss + p
        p = p * ss + (coef[..., k - 2] if k >= 2 else 0.0)
    kc_s = jnp.log1p(p)
    dk_s = dp / (1.0 + p)
    k2_s = 2.0 * hp / (1.0 + p) - dk_s * dk_s
    # s > 2
    sp = jnp.where(s > _SP_SWITCH, s, 2.0 * _SP_SWITCH)
    ea, e1 = jnp.exp(-sp * a), jnp.exp(-sp)
    g = 2.0 - ea - e1
    g1 = (a * ea + e1) / g
    g2 = -(a * a * ea + e1) / g
    kc_p = jnp.log(g) - jnp.log(sp) - l1a
    dk_p = g1 - 1.0 / sp
    k2_p = g2 - g1 * g1 + 1.0 / (sp * sp)
    # s < -2
    sn = jnp.where(s < -_SP_SWITCH, s, -2.0 * _SP_SWITCH)
    e1, eb = jnp.exp(sn), jnp.exp(sn * b)
    h = 1.0 - 2.0 * e1 + eb
    h1 = (b * eb - 2.0 * e1) / h
    h2 = (b * b * eb - 2.0 * e1) / h
    kc_n = jnp.log(h) - jnp.log(-sn) - l1a
    dk_n = h1 - 1.0 / sn
    k2_n = h2 - h1 * h1 + 1.0 / (sn * sn)

    pos, neg = s > _SP_SWITCH, s < -_SP_SWITCH

    def pick(vp, vn, vs):
        return jnp.where(pos, vp, jnp.where(neg, vn, vs))

    ref = pick(1.0, 0.0, m)
    return ref, pick(kc_p, kc_n, kc_s), pick(dk_p, dk_n, dk_s), pick(k2_p, k2_n, k2_s)


class _SPModel(NamedTuple):
    """Normalised weights w (sum 1) and per-entry constants, flat (n,); H0 cumulants of D."""

    w: jax.Array
    a: jax.Array
    b: jax.Array
    l1a: jax.Array
    m: jax.Array
    coef: jax.Array
    n_used: jax.Array  # entries with w > 0, float
    mean: jax.Array  # E D
    var: jax.Array  # Var D
    k3: jax.Array  # third cumulant of D
    k4: jax.Array  # fourth cumulant of D


def _sp_model(a, mask, c):
    a = jnp.abs(_f64(a))
    c = _f64(c)
    mask = jnp.ones(a.shape, bool) if mask is None else jnp.asarray(mask, bool)
    shape = jnp.broadcast_shapes(a.shape, c.shape, mask.shape)
    a = jnp.broadcast_to(a, shape).reshape(-1)
    c = jnp.broadcast_to(c, shape).reshape(-1)
    mask = jnp.broadcast_to(mask, shape).reshape(-1)
    used = mask & (a > 0) & jnp.isfinite(a)
    a = jnp.where(used, a, 0.0)
    total = jnp.sum(a)
    w = a / jnp.where(total > 0, total, 1.0)
    # not masked: the constants then do not depend on the mask (no copy per
    # watermark under vmap); entries with w = 0 contribute exact zeros
    c = jnp.where((c > 0) & (c < 1), c, 0.5)
    av, bv, l1a, m, coef = _v_constants(c)
    mu2, mu3, mu4 = 2.0 * coef[:, 0], 6.0 * coef[:, 1], 24.0 * coef[:, 2]
    return _SPModel(
        w, av, bv, l1a, m, coef,
        n_used=jnp.sum(used).astype(jnp.float64),
        mean=jnp.sum(w * m),
        var=jnp.sum(w * w * mu2),
        k3=jnp.sum(w**3 * mu3),
        k4=jnp.sum(w**4 * (mu4 - 3.0 * mu2 * mu2)),
    )  # fmt: skip


def _sp_sums(t, mod: _SPModel):
    """At saddlepoint parameters t (any shape): K'_D, 1 - K'_D, K''_D, t K'_D - K_D, K'_D - E D.

    D = sum w v, K_D(t) = sum K(t w); every sum is of terms that keep their
    relative precision (no large cancelling terms, whatever t).
    """
    t = _f64(t)[..., None]
    s = t * mod.w
    ref, kc, dk, k2 = _cgf_terms(s, mod.a, mod.b, mod.l1a, mod.m, mod.coef)
    w = mod.w
    kp = jnp.sum(w * (ref + dk), axis=-1)
    om = jnp.sum(w * ((1.0 - ref) - dk), axis=-1)
    kpp = jnp.sum(w * w * k2, axis=-1)
    legendre = jnp.sum(s * dk - kc, axis=-1)  # sum of s K'(s) - K(s) >= 0, term by term
    dev = jnp.sum(w * ((ref - mod.m) + dk), axis=-1)
    return kp, om, kpp, jnp.maximum(legendre, 0.0), dev


def _log1mexp(y):
    """ln(1 - e^y) for y <= 0."""
    return jnp.where(y > -math.log(2.0), jnp.log(-jnp.expm1(y)), jnp.log1p(-jnp.exp(y)))


def _log_lugannani_rice(r, u):
    """ln[Phi(-r) + phi(r) (1/u - 1/r)] for r, u > 0, written as ln phi(r) + ln S with
    S = R(r) - 1/r + 1/u (R the Mills ratio; for r >= 19 R - 1/r is its series), so the
    near-cancellation of Phi(-r) and phi(r)/r never happens. Where S <= 0 (not met for
    this model) Barndorff-Nielsen's r* = r + ln(u/r)/r, ln Phi(-r*), is used instead."""
    r_safe = jnp.where(r > 0, r, 1.0)
    u_safe = jnp.where(u > 0, u, 1.0)
    log_phi = -0.5 * r_safe * r_safe - _HALF_LOG_2PI
    rm = jnp.minimum(r_safe, 19.0)
    mills = jnp.exp(log_ndtr(-rm) + 0.5 * rm * rm + _HALF_LOG_2PI)
    inv = 1.0 / (r_safe * r_safe)
    q = jnp.zeros_like(r_safe)
    for coef in reversed(_MILLS[1:]):
        q = q * inv + coef
    q = q * inv / r_safe  # R(r) - 1/r for r >= 19
    diff = (r_safe - u_safe) / (r_safe * u_safe)  # 1/u - 1/r
    big = r_safe >= 19.0
    s = jnp.where(big, 1.0 / u_safe + q, mills + diff)
    ok = (s > 0) & jnp.isfinite(s)
    lr = log_phi + jnp.log(jnp.where(ok, s, 1.0))
    rstar = r_safe + jnp.log(u_safe / r_safe) / r_safe
    return jnp.where(ok, lr, log_ndtr(-rstar))


def _sp_log_tail_at(t, mod: _SPModel):
    """ln P(D >= K'_D(t)) by Lugannani-Rice, from the saddlepoint t alone.

    r = sign(t) sqrt(2 (t K' - K)), u = t sqrt(K''); both from the same t, so the
    value is that of d = K'_D(t) to full precision even near the mean, where
    1/u - 1/r -> -lambda_3 / 6 is a difference of two large terms. For
    |z| = |K'_D(t) - E D| / sd(D) < 1e-5 the Edgeworth expansion
    Phi(-z) + phi(z) [lambda_3 He_2(z) / 6 + lambda_4 He_3(z) / 24 + lambda_3^2 He_5(z) / 72]
    (the normal approximation with the exact variance, corrected by the exact
    skewness and kurtosis; Lugannani-Rice agrees with it to O(n^-3/2) there,
    so the switch is continuous to ~1e-10) is used instead.
    Returns (ln P, K'_D(t)).
    """
    kp, _, kpp, legendre, dev = _sp_sums(t, mod)
    t = _f64(t)
    rr = jnp.sqrt(2.0 * legendre)
    uu = jnp.abs(t) * jnp.sqrt(kpp)
    lr = _log_lugannani_rice(rr, uu)
    lnp = jnp.where(t > 0, lr, _log1mexp(lr))
    sd = jnp.sqrt(mod.var)
    z = dev / sd
    lam3 = mod.k3 / (sd * mod.var)
    lam4 = mod.k4 / (mod.var * mod.var)
    zc = jnp.clip(z, -_SP_WINDOW, _SP_WINDOW)
    z2 = zc * zc
    corr = (
        lam3 / 6.0 * (z2 - 1.0)
        + lam4 / 24.0 * zc * (z2 - 3.0)
        + lam3 * lam3 / 72.0 * zc * ((z2 - 10.0) * z2 + 15.0)
    )
    phi = math.exp(-_HALF_LOG_2PI) * (1.0 - 0.5 * z2)  # phi(z) to 1e-21 for |z| < 1e-5
    edge = 0.5 - phi * zc * (1.0 + z2 / 3.0) + phi * corr  # Phi(-z) = 1/2 - int_0^z phi
    lnp = jnp.where(jnp.abs(z) < _SP_WINDOW, jnp.log(edge), lnp)
    return lnp, kp


def _sp_solve(d, mod: _SPModel):
    """The saddlepoint t with K'_D(t) = d, for 0 < d < 1, by safeguarded Newton.

    Above the mean the root of ln(1 - K'_D(t)) = ln(1 - d) is sought in
    [0, 2n/(1-d)] (K'(s) > 1 - 1/s for s > 0, so K'_D(t) > 1 - n/t), below it
    that of ln K'_D(t) = ln d in [-6n/d, 0] (K'(s) < 3/|s| for s < 0): in the
    tails 1 - K'_D ~ n/t and K'_D ~ n/|t|, so Newton on these logarithms is
    nearly linear from the centre to d = 1 - 2^-53. The start is the normal
    guess (d - E D) / Var D; a Newton step longer than |t| is taken in ln|t|
    instead (the scale is wrong: t grows by e^(step/t), not by step), and a
    step that leaves the bracket is replaced by the midpoint in asinh(t)
    (bisection in log scale for large |t|); the bracket shrinks at every
    step. Fixed step count (24; 10 sufficed everywhere in tests from d = 1e-15
    to 1 - 2^-53, n = 1 .. 3000, weights over up to 4 decades, c per entry).
    """
    n = jnp.maximum(mod.n_used, 1.0)
    upper = d >= mod.mean
    # twice the bounds, so that a root next to n/(1-d) (one dominant weight) is inside
    lo = jnp.where(upper, 0.0, -6.0 * n * jnp.minimum(1.0 / d, _SP_TMAX))
    hi = jnp.where(upper, 2.0 * n * jnp.minimum(1.0 / (1.0 - d), _SP_TMAX), 0.0)
    t0 = jnp.clip((d - mod.mean) / mod.var, lo, hi)
    log_d, log_1md = jnp.log(d), jnp.log1p(-d)

    def body(_, carry):
        t, lo, hi = carry
        kp, om, kpp, _, _ = _sp_sums(t, mod)
        g = jnp.where(upper, log_1md - jnp.log(om), jnp.log(kp) - log_d)  # increasing in t
        dg = kpp / jnp.where(upper, om, kp)
        lo = jnp.where(g <= 0, t, lo)
        hi = jnp.where(g >= 0, t, hi)  # g = 0: lo = hi = t, stays there
        step = -g / dg
        lin = t + step
        logn = t * jnp.exp(jnp.clip(step / jnp.where(t == 0, 1.0, t), -60.0, 60.0))
        # |step| > |t|: the scale is wrong, take the Newton step in ln|t| instead
        tn = jnp.where(jnp.abs(step) > jnp.abs(t), logn, lin)
        mid = jnp.sinh(0.5 * (jnp.arcsinh(lo) + jnp.arcsinh(hi)))
        inside = (tn > lo) & (tn < hi) & jnp.isfinite(tn)
        return jnp.where(inside, tn, mid), lo, hi

    t, _, _ = jax.lax.fori_loop(0, _SP_NEWTON, body, (t0, lo, hi))
    return t


@jax.jit
def log_tail_saddlepoint(d, a, mask, c):
    """ln P(sum a_i v_i >= d sum a_i | H0), saddlepoint (Lugannani-Rice) approximation.

    The v_i are independent with the in-cell H0 model of :func:`h0_v_moments`
    (x uniform in its cell): v has density 1/(1+a) on (0, 1-a] and 2/(1+a) on
    (1-a, 1], a = (1 - c_i)/(1 + c_i), cumulant generating function exactly
    K(s) = ln([2 (e^s - 1) - (e^{s(1-a)} - 1)] / (s (1 + a))). With D the
    weighted mean of the v and t the root of K'_D(t) = d (:func:`_sp_solve`),
    r = sign(t) sqrt(2 (t d - K_D(t))), u = t sqrt(K''_D(t)):

        P(D >= d) ~ 1 - Phi(r) + phi(r) (1/u - 1/r)      (Lugannani and Rice 1980)

    evaluated in log space throughout (below the mean as ln(1 - P(D < d))), so
    tails like 1e-300 and 1e-5000 come out with full relative precision in the
    log. Unlike the normal approximation it follows the lighter-than-Gaussian
    tail of a weighted sum of bounded variables. Its relative error in P,
    measured (tests): at most 10.5% for a single weight, 6% for two equal ones,
    2.5% for 20 weights spread over two decades and 1% for 80 (from 1e-1 down
    to 1e-100), ~1/(12 n) in the far tail near d = 1.

    Args:
      d: thresholds, any shape (the result has this shape).
      a: weights |u'| > 0, any shape; reduced over all axes (entries with
        a = 0, non-finite a, or mask False are left out).
      mask: boolean, broadcastable with ``a`` (S_F), or None for all.
      c: strengths in (0, 1), scalar or broadcastable with ``a`` (per entry).

    Returns:
      float64 of d's shape: 0 for d <= 0 (P = 1), -inf for d >= 1 (P = 0:
      D <= 1 and P(D = 1) = 0), 0 if no entry is used (the empty-band
      convention of :func:`detection_ratio`), nan for nan d.
    """
    mod = _sp_model(a, mask, c)
    d = _f64(d)
    inner = (d > 0) & (d < 1)
    dd = jnp.where(inner, d, 0.5)
    t = _sp_solve(dd, mod)
    lnp, _ = _sp_log_tail_at(t, mod)
    out = jnp.where(d >= 1.0, -jnp.inf, jnp.where(d <= 0.0, 0.0, lnp))
    out = jnp.where(jnp.isnan(d), jnp.nan, out)
    return jnp.where(mod.n_used > 0, out, jnp.where(jnp.isnan(d), jnp.nan, 0.0))


def threshold_for_pfa_saddlepoint(pfa_or_log10, a, mask, c, *, log10=None):
    """The threshold T with P(D >= T | H0) = pfa under :func:`log_tail_saddlepoint`.

    ``pfa_or_log10``: any shape; with ``log10=None`` a value in (0, 1] is a
    probability and a value <= 0 its log10 (the two readings agree at Pfa = 1),
    so 1e-3 and -3.0 ask for the same threshold and -400 is a Pfa of 1e-400;
    ``log10=True`` / ``False`` forces one reading. ``a``, ``mask``, ``c`` as in
    :func:`log_tail_saddlepoint` (the weights |u'| over S_F, the strengths).

    Bisection on the saddlepoint parameter t (110 steps on asinh t, that is on
    log t in the tails): Lugannani-Rice is evaluated from t alone and
    d = K'_D(t) increases with t, so this is bisection on d with one CGF pass
    per step and no inner root finding. Returns T = K'_D(t) in [0, 1], the
    float at or just above the exact threshold, so that
    ``log_tail_saddlepoint(T) <= ln pfa`` (near D = 1 the floats are 1.1e-16
    apart and, with n weights, one step changes ln Pfa by about n ulp / (1 - T)).
    0 for Pfa >= 1, 1.0 where the target lies beyond the largest float below 1
    (only D = 1 itself passes; its Pfa is 0), nan if no entry is used.
    """
    x = _f64(pfa_or_log10)
    if log10 is None:
        target = jnp.where(x > 0, jnp.log(jnp.where(x > 0, x, 1.0)), x * _LN10)
    elif log10:
        target = x * _LN10
    else:
        target = jnp.log(x)
    return _threshold_saddlepoint(target, a, mask, c)


@jax.jit
def _threshold_saddlepoint(target, a, mask, c):
    """:func:`threshold_for_pfa_saddlepoint` for a target ln Pfa."""
    mod = _sp_model(a, mask, c)
    n = jnp.maximum(mod.n_used, 1.0)
    lo = jnp.full(target.shape, -jnp.arcsinh(3.0 * n * _SP_TMAX))
    hi = jnp.full(target.shape, jnp.arcsinh(n * _SP_TMAX))
    reachable = _sp_log_tail_at(jnp.sinh(hi), mod)[0] < target

    def body(_, carry):
        lo, hi = carry
        mid = 0.5 * (lo + hi)
        above = _sp_log_tail_at(jnp.sinh(mid), mod)[0] > target  # P too large: raise t
        return jnp.where(above, mid, lo), jnp.where(above, hi, mid)

    lo, hi = jax.lax.fori_loop(0, _SP_BISECT, body, (lo, hi))
    t = jnp.sinh(hi)
    kp, om, _, _, _ = _sp_sums(t, mod)
    thr = jnp.clip(jnp.where(t > 0, 1.0 - om, kp), 0.0, 1.0)  # 1 - om: no n eps from sum w

    # rounded to a float, T may fall an ulp short of K'_D(t): step up while
    # P(D >= T) > pfa, so that the returned T never states a larger Pfa
    def fix(_, thr):
        inner = (thr > 0) & (thr < 1)
        lp = _sp_log_tail_at(_sp_solve(jnp.where(inner, thr, 0.5), mod), mod)[0]
        return jnp.where(inner & (lp > target), jnp.nextafter(thr, 2.0), thr)

    thr = jax.lax.fori_loop(0, 2, fix, thr)
    thr = jnp.where(reachable, thr, 1.0)
    thr = jnp.where(target >= 0, 0.0, thr)
    return jnp.where(mod.n_used > 0, thr, jnp.nan)


_PFA_MODELS = ("saddlepoint", "gaussian")


def _band_stats(a, ratio, sel, c, mean, pfa_model):
    """One band, entries already restricted to the band: (K, n_band) arrays."""
    count = jnp.sum(sel).astype(jnp.int64)
    s1 = jnp.sum(jnp.where(sel, a, 0.0))
    s_num = jnp.sum(jnp.where(sel, a * ratio, 0.0))
    s2 = jnp.sum(jnp.where(sel, a * a, 0.0))
    ok = count > 0
    safe = jnp.where(ok, s1, 1.0)
    d = jnp.where(ok, 1.0 - s_num / safe, jnp.nan)
    sigma = jnp.where(ok, jnp.sqrt(s2 / 12.0) / safe, jnp.nan)
    dd = jnp.where(ok, d, 1.0)
    if pfa_model == "gaussian":
        log_pfa = _log_pfa(dd, jnp.where(ok, sigma, 1.0), mean)
    else:
        log_pfa = log_tail_saddlepoint(dd, a, sel, c)
    log_pfa = jnp.where(ok, log_pfa, 0.0)
    return d, jnp.exp(log_pfa), log_pfa / _LN10, count, sigma


@functools.partial(jax.jit, static_argnames=("n_low", "n_high", "pfa_model"))
def _detection_ratio(coeffs, w, c, t_min, mean, *, n_low, n_high, pfa_model):
    n_max = _n_max_from(coeffs.shape[-1])
    low, high = band_masks(n_max, n_low, n_high)
    ratio, _, _, in_lattice = _residual_ratio(coeffs, w, c, t_min)
    a = jnp.abs(_f64(coeffs))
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
    coeffs, w, c, t_min, n_low: int, n_high: int, *, mean=0.5, pfa_model: str = "saddlepoint"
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
    _check_bands(n_low, n_high, _n_max_from(coeffs.shape[-1]))
    if pfa_model not in _PFA_MODELS:
        raise ValueError(f"pfa_model must be one of {_PFA_MODELS}, got {pfa_model!r}")
    return _detection_ratio(
        coeffs, w, c, t_min, mean, n_low=int(n_low), n_high=int(n_high), pfa_model=pfa_model
    )


# ---------------------------------------------------------------------------
# Thresholds and H0 moments
# ---------------------------------------------------------------------------


@jax.jit
def threshold_for_pfa(pfa, sigma, mean=0.5):
    """T with P(D >= T | H0) = pfa under the Gaussian model: mean - sigma * ndtri(pfa).

    ``pfa`` in (0, 1); broadcasts with ``sigma``. For pfa below ~1e-300 use
    :func:`threshold_for_log10_pfa`.
    """
    return mean - _f64(sigma) * ndtri(_f64(pfa))


def _inverse_log_ndtr(y):
    """x with log_ndtr(x) = y (y <= 0), accurate for y down to -1e300."""
    y = _f64(y)
    direct = ndtri(jnp.exp(jnp.maximum(y, -700.0)))
    # Deep tail: y ~ -x^2/2 - log(-x) - log(2 pi)/2, then Newton on log_ndtr.
    yy = jnp.minimum(y, -1.0)
    x = -jnp.sqrt(-2.0 * yy - jnp.log(-2.0 * yy) - math.log(2.0 * math.pi))
    for _ in range(6):
        lp = log_ndtr(x)
        log_pdf = -0.5 * x * x - 0.5 * math.log(2.0 * math.pi)
        x = x - (lp - yy) / jnp.exp(log_pdf - lp)
    return jnp.where(y > -600.0, direct, x)


@jax.jit
def threshold_for_log10_pfa(log10_pfa, sigma, mean=0.5):
    """T with log10 P(D >= T | H0) = log10_pfa (any value <= 0, e.g. -400)."""
    x = _inverse_log_ndtr(_f64(log10_pfa) * _LN10)
    return mean - _f64(sigma) * x


@jax.jit
def h0_v_moments(c):
    """(mean, variance) of v under H0 when x = |u'(1-cw)| is uniform within its cell.

    The paper's App. C model gives (1/2, 1/12). With x uniform on [d^{j-1}, d^j),
    y = (x - q^j) / (c d^j) is uniform on [-a, 1) with a = (1 - c)/(1 + c), and
    v = 1 - |y|: E|y| = (1 + a^2) / (2 (1 + a)), E y^2 = (1 + a^3) / (3 (1 + a)).
    For c = 0.01: mean 0.50490, variance 0.08174 (measured with random u, w:
    0.5050, 0.0817).
    """
    c = _f64(c)
    a = (1.0 - c) / (1.0 + c)
    m1 = (1.0 + a * a) / (2.0 * (1.0 + a))
    m2 = (1.0 + a**3) / (3.0 * (1.0 + a))
    return 1.0 - m1, m2 - m1 * m1


# ---------------------------------------------------------------------------
# Equal error rate and ROC
# ---------------------------------------------------------------------------


def _as_sample(x, name):
    x = _f64(x).reshape(-1)
    if x.shape[0] < 2:
        raise ValueError(f"{name} needs at least 2 values, got {x.shape[0]}")
    return x


@jax.jit
def _gaussian_fit(d0, d1):
    m0, m1 = jnp.mean(d0), jnp.mean(d1)
    s0, s1 = jnp.std(d0, ddof=1), jnp.std(d1, ddof=1)
    return m0, s0, m1, s1


@jax.jit
def _gaussian_eer(d0, d1):
    m0, s0, m1, s1 = _gaussian_fit(d0, d1)
    delta = m1 - m0
    spread = s0 + s1
    # Pfa(T) = Phi(-(T - m0)/s0), Pfr(T) = Phi((T - m1)/s1); Phi is monotone, so they
    # are equal iff -(T - m0)/s0 = (T - m1)/s1: T = (m0 s1 + m1 s0)/(s0 + s1) and
    # EER = Phi(-(m1 - m0)/(s0 + s1)) -- exact, no root finding, log space.
    zero = spread <= 0
    arg = jnp.where(
        zero,
        jnp.where(delta > 0, -jnp.inf, jnp.where(delta < 0, jnp.inf, 0.0)),
        -delta / jnp.where(zero, 1.0, spread),
    )
    log_eer = log_ndtr(arg)
    return GaussianEER(log_eer / _LN10, jnp.exp(log_eer))


def gaussian_eer(d_h0, d_h1) -> GaussianEER:
    """Equal error rate of D under a Gaussian fit (mean, std with ddof=1) of each sample.

    Sec. V: "for the estimation of extremely low EER values, a Gaussian
    distribution is assumed both for Pfa and Pfr". With H0 ~ N(m0, s0^2) and
    H1 ~ N(m1, s1^2) the crossing Pfa(T) = Pfr(T) is at
    T = (m0 s1 + m1 s0) / (s0 + s1), where EER = Phi(-(m1 - m0) / (s0 + s1));
    for s0 = s1 = s this is Phi(-(m1 - m0) / (2 s)). Computed with log_ndtr, so
    EERs like 1e-35 or 1e-200 (and below 1e-308, in log10) come out exact.
    Zero spread in both samples gives EER 0 (m1 > m0), 1/2 (equal) or 1.

    Args: d_h0 (n0,), d_h1 (n1,), n0, n1 >= 2 (flattened). Returns :class:`GaussianEER`.
    """
    return _gaussian_eer(_as_sample(d_h0, "d_h0"), _as_sample(d_h1, "d_h1"))


def gaussian_eer_threshold(d_h0, d_h1):
    """The threshold T at which the two Gaussian fits give Pfa(T) = Pfr(T)."""
    m0, s0, m1, s1 = _gaussian_fit(_as_sample(d_h0, "d_h0"), _as_sample(d_h1, "d_h1"))
    spread = s0 + s1
    return jnp.where(spread > 0, (m0 * s1 + m1 * s0) / jnp.where(spread > 0, spread, 1.0), m0)


@jax.jit
def _empirical_roc(d0, d1):
    s0 = jnp.sort(d0)
    s1 = jnp.sort(d1)
    inf = jnp.array([jnp.inf])
    thr = jnp.concatenate([-inf, jnp.sort(jnp.concatenate([d0, d1])), inf])
    n0 = jnp.float64(d0.shape[0])
    n1 = jnp.float64(d1.shape[0])
    pfa = (n0 - jnp.searchsorted(s0, thr, side="left").astype(jnp.float64)) / n0
    pfr = jnp.searchsorted(s1, thr, side="left").astype(jnp.float64) / n1
    return ROC(thr, pfa, pfr)


def empirical_roc(d_h0, d_h1) -> ROC:
    """Empirical ROC (Sec. V): for every threshold T among -inf, the pooled sorted
    values and +inf, pfa = fraction of d_h0 >= T (eq. 68), pfr = fraction of
    d_h1 < T (eq. 69). Inputs (n0,), (n1,) must be finite (drop the nan of empty
    bands first). Returns :class:`ROC` of arrays of shape (n0 + n1 + 2,)."""
    d0 = _f64(d_h0).reshape(-1)
    d1 = _f64(d_h1).reshape(-1)
    if d0.shape[0] < 1 or d1.shape[0] < 1:
        raise ValueError("empirical_roc needs non-empty samples")
    return _empirical_roc(d0, d1)


def empirical_eer(roc: ROC):
    """min over T of max(pfa(T), pfr(T)): the empirical equal error rate of a ROC."""
    return jnp.min(jnp.maximum(roc.pfa, roc.pfr))


# ---------------------------------------------------------------------------
# Random watermarks generated on the fly (H0 protocol)
# ---------------------------------------------------------------------------

_GAMMA = np.uint64(0x9E3779B97F4A7C15)  # SplitMix64 Weyl increment
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)
_B_STEP = np.uint64((int(_GAMMA) << 32) % (1 << 64))  # 2^32 * gamma mod 2^64


def _mix64(z):
    z = (z ^ (z >> np.uint64(30))) * _MIX1
    z = (z ^ (z >> np.uint64(27))) * _MIX2
    return z ^ (z >> np.uint64(31))


def _bits_to_w(bits):
    """Top 53 bits -> u in [0, 1) -> w = 2u - 1 in [-1, 1) (exact in float64)."""
    u = (bits >> np.uint64(11)).astype(jnp.float64) * (2.0**-53)
    return 2.0 * u - 1.0


def _entry_offsets(seed, patch, flat):
    """seed + (patch * 2^16 + flat + 1) * gamma (uint64, wraps): the per-entry part."""
    k = (patch.astype(jnp.uint64) << np.uint64(16)) + flat.astype(jnp.uint64) + np.uint64(1)
    return seed + k * _GAMMA


def _sequence_w(seed, b, offsets):
    """w[b, e] for sequence indices b (B,) and entry offsets (E,): shape (B, E)."""
    state = b.astype(jnp.uint64)[:, None] * _B_STEP + offsets[None, :]
    return _bits_to_w(_mix64(state))


@functools.partial(
    jax.tree_util.register_dataclass,
    data_fields=["seed"],
    meta_fields=["n_sequences", "n_patches", "n_max"],
)
@dataclasses.dataclass(frozen=True)
class RandomWatermarks:
    """B watermark sequences of shape (K, (n_max+1)^2), defined lazily by a seed.

    Sequence b, patch i, flat index p = n*n + n + m holds w = 2u - 1, u the top
    53 bits of SplitMix64's output mix(seed + (b 2^32 + i 2^16 + p + 1) gamma)
    times 2^-53 (Steele, Lea, Flood, OOPSLA 2014; the counter-based form of
    SplitMix64), and 0 where n + m is odd or (n, m) = (0, 0). Every entry is a
    function of (seed, b, i, p) alone, so it does not depend on B, K, n_max or
    on how a computation is blocked, and a kernel can generate just the entries
    it needs. This is a statistical generator for H0 simulation (Sec. V: many
    keys per patch group), not a keyed cipher: embedding uses
    :func:`jaxmark.scheme.keys.watermark_sequence`. Limits: B <= 2^32, K <= 2^16,
    n_max <= 254. The repr hides the seed.
    """

    seed: jax.Array  # uint64, shape ()
    n_sequences: int
    n_patches: int
    n_max: int

    def __repr__(self) -> str:
        return (
            f"RandomWatermarks(n_sequences={self.n_sequences}, n_patches={self.n_patches}, "
            f"n_max={self.n_max}, seed=<hidden>)"
        )

    __str__ = __repr__

    def __len__(self) -> int:
        return self.n_sequences

    @property
    def shape(self) -> tuple[int, int, int]:
        """(B, K, n_coef) of the batch this stands for."""
        return (self.n_sequences, self.n_patches, (self.n_max + 1) ** 2)

    def materialize(self, start: int = 0, stop: int | None = None) -> jax.Array:
        """Sequences ``start:stop`` as a float64 array (stop - start, K, n_coef)."""
        stop = self.n_sequences if stop is None else stop
        if not 0 <= start <= stop <= self.n_sequences:
            raise ValueError(f"bad range {start}:{stop} for {self.n_sequences} sequences")
        return _materialize(self.seed, start, stop - start, self.n_patches, self.n_max)


@functools.partial(jax.jit, static_argnums=(2, 3, 4))
def _materialize(seed, start, count, n_patches, n_max):
    n_coef = (n_max + 1) ** 2
    patch = jnp.repeat(jnp.arange(n_patches), n_coef)
    flat = jnp.tile(jnp.arange(n_coef), n_patches)
    offsets = _entry_offsets(seed, patch, flat)
    b = jnp.asarray(start, jnp.uint64) + jnp.arange(count, dtype=jnp.uint64)
    w = _sequence_w(seed, b, offsets).reshape(count, n_patches, n_coef)
    return jnp.where(jnp.asarray(_keys.watermark_mask(n_max)), w, 0.0)


def random_watermarks(key, B: int, K: int, n_max: int) -> RandomWatermarks:
    """B random watermark sequences (K, (n_max+1)^2) for H0 simulation, generated lazily.

    ``key``: a JAX PRNG key (or anything :func:`jaxmark.scheme.keys.key_streams`
    accepts); the 64-bit seed is ``jax.random.bits(key, (2,), uint32)`` joined
    big-endian. Pass the result to :func:`batch_detection_ratio` in place of a
    (B, K, n_coef) array, or call ``.materialize()`` for (part of) the array.
    """
    for name, val, hi in (("B", B, 1 << 32), ("K", K, 1 << 16), ("n_max", n_max, 255)):
        if isinstance(val, bool) or not isinstance(val, (int, np.integer)):
            raise TypeError(f"{name} must be an int")
        lo = 0 if name == "n_max" else 1
        if not lo <= val < hi:
            raise ValueError(f"{name} must be in [{lo}, {hi}), got {val}")
    key = _keys._as_key(key)
    words = jax.random.bits(key, (2,), dtype=jnp.uint32).astype(jnp.uint64)
    seed = (words[0] << np.uint64(32)) | words[1]
    return RandomWatermarks(seed, int(B), int(K), int(n_max))


# ---------------------------------------------------------------------------
# Batch detection
# ---------------------------------------------------------------------------


_CHUNK = 16  # entries per inner-loop step of the batch kernel (unrolled)


def _entry_constants(coeffs, c, t_min, low, high):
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

    Returns (consts, n_candidates): consts is a tuple of (E_pad,) arrays
    (a, c, t, D0, P0, P1, Qc, is_low as 0/1, patch, flat) with padding entries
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
    p0 = a / (cb * d0)
    p1 = a / (cb * d1)
    qc = a * (1.0 - cb) / cb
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
        a, c, t, d0, p0, p1, qc, lo, pt, fl = (
            jax.lax.dynamic_slice_in_dim(x, k * _CHUNK, _CHUNK) for x in consts
        )
        w = jax.lax.optimization_barrier(w_rows(pt, fl, k * _CHUNK))
        for e in range(_CHUNK):
            x = a[e] * (1.0 - c[e] * w[e])
            m = x >= t[e]
            y = jnp.where(m, jnp.abs(x * jnp.where(x >= d0[e], p1[e], p0[e]) - qc[e]), 0.0)
            den = jnp.where(m, a[e], 0.0)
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


@functools.partial(jax.jit, static_argnames=("n_low", "n_high", "block_size", "n_seq"))
def _batch_random(coeffs, seed, c, t_min, *, n_low, n_high, block_size, n_seq):
    k, n_coef = coeffs.shape
    low, high = band_masks(_n_max_from(n_coef), n_low, n_high)
    consts, n_cand = _entry_constants(coeffs, c, t_min, low, high)
    offsets = _entry_offsets(seed, consts[8], consts[9])
    n_blocks = -(-n_seq // block_size)

    def one(ib):
        b = ib.astype(jnp.uint64) * np.uint64(block_size) + jnp.arange(block_size, dtype=jnp.uint64)
        bstate = b * _B_STEP

        def w_rows(pt, fl, start):
            off = jax.lax.dynamic_slice_in_dim(offsets, start, _CHUNK)
            return _bits_to_w(_mix64(off[:, None] + bstate[None, :]))

        return _block_kernel(consts, n_cand, w_rows, block_size)

    dl, dh = jax.lax.map(one, jnp.arange(n_blocks, dtype=jnp.int64))
    return dl.reshape(-1)[:n_seq], dh.reshape(-1)[:n_seq]


@functools.partial(jax.jit, static_argnames=("n_low", "n_high", "block_size"))
def _batch_array(coeffs, w_batch, c, t_min, *, n_low, n_high, block_size):
    k, n_coef = coeffs.shape
    n_seq = w_batch.shape[0]
    low, high = band_masks(_n_max_from(n_coef), n_low, n_high)
    consts, n_cand = _entry_constants(coeffs, c, t_min, low, high)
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


def batch_detection_ratio(coeffs, w_batch, c, t_min, n_low: int, n_high: int, *, block_size=4096):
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

    Returns:
      (d_low, d_high), each float64 (B,); nan where the band's S_F is empty.
      Equal to :func:`detection_ratio` per sequence up to round-off (about 1e-14).
    """
    coeffs = _f64(coeffs)
    if coeffs.ndim != 2:
        raise ValueError(f"coeffs must be (K, n_coef), got shape {coeffs.shape}")
    k, n_coef = coeffs.shape
    n_max = _n_max_from(n_coef)
    _check_bands(n_low, n_high, n_max)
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
            coeffs, w_batch.seed, c, t_min, block_size=bs, n_seq=w_batch.n_sequences, **kw
        )
    w_batch = _f64(w_batch)
    if w_batch.ndim != 3 or w_batch.shape[1:] != (k, n_coef):
        raise ValueError(f"w_batch must be (B, {k}, {n_coef}), got shape {w_batch.shape}")
    bs = int(max(1, min(block_size, w_batch.shape[0])))
    return _batch_array(coeffs, w_batch, c, t_min, block_size=bs, **kw)
