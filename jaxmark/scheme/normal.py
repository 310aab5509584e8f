"""The standard normal's log-CDF and its inverse, float64 and exact far into the tail.

False-alarm probabilities such as 1e-300 or 1e-5000 are carried as logarithms.
``jax.scipy.special.log_ndtr`` loses relative precision below x = -20, so
:func:`log_ndtr` switches to the Mills-ratio series there, and
:func:`inverse_log_ndtr` inverts it by Newton steps where ``ndtri`` would underflow.
"""

from __future__ import annotations

import math

import jax.numpy as jnp
from jax.scipy.special import log_ndtr as _jax_log_ndtr
from jax.scipy.special import ndtri

__all__ = ["LN10", "MILLS", "inverse_log_ndtr", "log_ndtr"]

LN10 = math.log(10.0)

# (-1)^k (2k-1)!! for k = 0..12: the asymptotic series of the Mills ratio.
MILLS = [(-1.0) ** k * math.prod(range(1, 2 * k, 2)) for k in range(13)]


def _f64(x):
    return jnp.asarray(x, dtype=jnp.float64)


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
    for coef in reversed(MILLS):
        r = r * inv + coef
    tail = -0.5 * t * t - jnp.log(t) - 0.5 * math.log(2.0 * math.pi) + jnp.log(r)
    return jnp.where(x < -19.0, tail, _jax_log_ndtr(jnp.maximum(x, -19.0)))


def inverse_log_ndtr(y):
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
