"""Equal error rate and ROC of two samples of D (Sec. V of the paper).

The Gaussian-fit EER follows the paper ("for the estimation of extremely low EER
values, a Gaussian distribution is assumed both for Pfa and Pfr") in closed form and
in log space, so EERs far below what a sample can show come out exact; the empirical
ROC and EER are the plain counts.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from jaxmark.kernel_cache import kernel
from jaxmark.scheme.normal import LN10, log_ndtr

__all__ = [
    "GaussianEER",
    "ROC",
    "empirical_eer",
    "empirical_roc",
    "gaussian_eer",
    "gaussian_eer_threshold",
]


class GaussianEER(NamedTuple):
    """Equal error rate of two Gaussian fits: ``log10_eer`` and ``eer`` (float64)."""

    log10_eer: jax.Array
    eer: jax.Array


class ROC(NamedTuple):
    """Empirical ROC: ``thresholds`` (n0 + n1 + 2,), ``pfa`` = P(D0 >= T), ``pfr`` = P(D1 < T)."""

    thresholds: jax.Array
    pfa: jax.Array
    pfr: jax.Array


def _f64(x):
    return jnp.asarray(x, dtype=jnp.float64)


def _as_sample(x, name):
    x = _f64(x).reshape(-1)
    if x.shape[0] < 2:
        raise ValueError(f"{name} needs at least 2 values, got {x.shape[0]}")
    return x


@kernel
def _gaussian_fit(d0, d1):
    m0, m1 = jnp.mean(d0), jnp.mean(d1)
    s0, s1 = jnp.std(d0, ddof=1), jnp.std(d1, ddof=1)
    return m0, s0, m1, s1


@kernel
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
    return GaussianEER(log_eer / LN10, jnp.exp(log_eer))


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


@kernel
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
