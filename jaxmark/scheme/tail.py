"""The H0 tail of D_F by the saddlepoint (Lugannani-Rice) approximation.

Under H0 each v_i is modelled with x = |u'(1 - c w)| uniform in its lattice cell: v
has density 1/(1+a) on (0, 1-a] and 2/(1+a) on (1-a, 1], a = (1-c)/(1+c), per
coefficient (:func:`h0_v_moments` gives its mean and variance). Its cumulant
generating function is elementary, so the tail of the weighted mean D = sum a_i v_i /
sum a_i follows from the Lugannani-Rice formula, evaluated in log space from the bulk
down to far below 1e-300. This is what the detector states as Pfa: D is a weighted
mean of bounded variables in which a few weights dominate, and its tail is much
lighter than the Gaussian of Appendix C (:mod:`.gaussian`).
:func:`threshold_for_pfa_saddlepoint` inverts the tail.
"""

from __future__ import annotations

import math
from functools import partial
from typing import NamedTuple

import jax
import jax.numpy as jnp

from jaxmark.kernel_cache import kernel
from jaxmark.scheme.normal import LN10, MILLS, log_ndtr

__all__ = ["h0_v_moments", "log_tail_saddlepoint", "threshold_for_pfa_saddlepoint"]

_SP_ORDER = 22  # highest power of the series of K(s) - s m about s = 0
_SP_SWITCH = 2.0  # |s| <= this: the series; beyond: the closed forms
_SP_NEWTON = 24  # safeguarded Newton steps for t(d) (10 suffice in all cases tried)
_SP_BISECT = 110  # bisection steps on asinh(t) for a threshold
_SP_WINDOW = 1e-5  # |z| below this: Edgeworth (normal + skewness, kurtosis) at the mean
_SP_TMAX = 2.0**55  # |t| / n_used never beyond: 1 - d and d below 2^-55 are not floats near 1
_HALF_LOG_2PI = 0.5 * math.log(2.0 * math.pi)


def _f64(x):
    return jnp.asarray(x, dtype=jnp.float64)


@kernel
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
    for coef in reversed(MILLS[1:]):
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


@kernel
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
    return _threshold_saddlepoint(_f64(pfa_or_log10), a, mask, c, log10)


@partial(kernel, static_argnums=4)
def _threshold_saddlepoint(x, a, mask, c, log10):
    """:func:`threshold_for_pfa_saddlepoint`, the reading of x included (one compiled
    kernel: each eager operation is a kernel of its own to trace and load)."""
    if log10 is None:
        target = jnp.where(x > 0, jnp.log(jnp.where(x > 0, x, 1.0)), x * LN10)
    elif log10:
        target = x * LN10
    else:
        target = jnp.log(x)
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
