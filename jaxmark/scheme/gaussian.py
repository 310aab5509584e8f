"""The paper's Gaussian H0 model of D_F (Appendix C, eq. 68) and its thresholds.

Appendix C takes the v as i.i.d. U(0, 1) (eq. 83): given the weights a = |u'|, D_F
has mean 1/2 (eq. 84) and variance sum a^2 / (12 (sum a)^2), and by the CLT
Pfa(T) = Phi(-(T - 1/2) / sigma_F). Everything is in log space (:mod:`.normal`).
The ``mean`` arguments let a caller use the in-cell model's mean
(:func:`jaxmark.scheme.tail.h0_v_moments`) in place of 1/2. The detector states
its Pfa with the saddlepoint tail (:mod:`.tail`): the CLT overstates small Pfa,
because D is a weighted mean of bounded variables with a much lighter tail.
"""

from __future__ import annotations

import jax.numpy as jnp
from jax.scipy.special import ndtri

from jaxmark.kernel_cache import kernel
from jaxmark.scheme.normal import LN10, inverse_log_ndtr, log_ndtr
from jaxmark.scheme.tail import h0_v_moments

__all__ = [
    "detection_sigma",
    "false_alarm_probability",
    "log10_false_alarm_probability",
    "gaussian_log_pfa",
    "threshold_for_log10_pfa",
    "threshold_for_pfa",
]


def _f64(x):
    return jnp.asarray(x, dtype=jnp.float64)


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


def gaussian_log_pfa(d, sigma, mean):
    """ln P(D >= d | H0) = log_ndtr(-(d - mean) / sigma)."""
    return log_ndtr(-(_f64(d) - mean) / _f64(sigma))


@kernel
def false_alarm_probability(d, sigma, mean=0.5):
    """Pfa = P(D >= d | H0) = Phi(-(d - mean) / sigma) (eq. 68, Gaussian H0). Broadcasts."""
    return jnp.exp(gaussian_log_pfa(d, sigma, mean))


@kernel
def log10_false_alarm_probability(d, sigma, mean=0.5):
    """log10 Pfa, via log_ndtr: exact (relative 1e-15) down to 1e-300 and far below."""
    return gaussian_log_pfa(d, sigma, mean) / LN10


@kernel
def threshold_for_pfa(pfa, sigma, mean=0.5):
    """T with P(D >= T | H0) = pfa under the Gaussian model: mean - sigma * ndtri(pfa).

    ``pfa`` in (0, 1); broadcasts with ``sigma``. For pfa below ~1e-300 use
    :func:`threshold_for_log10_pfa`.
    """
    return mean - _f64(sigma) * ndtri(_f64(pfa))


@kernel
def threshold_for_log10_pfa(log10_pfa, sigma, mean=0.5):
    """T with log10 P(D >= T | H0) = log10_pfa (any value <= 0, e.g. -400)."""
    x = inverse_log_ndtr(_f64(log10_pfa) * LN10)
    return mean - _f64(sigma) * x
