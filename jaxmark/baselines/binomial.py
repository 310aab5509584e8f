"""Zero-bit detection from a multi-bit payload: matches between bit strings, binomial tail.

A multi-bit scheme becomes a zero-bit detector by comparing the extracted bits with the
bits the key says were embedded. On an unmarked mesh (or with the wrong key) the key's
bits are independent fair coins, so the number of matching bits ``M`` out of ``n`` is
``Binomial(n, 1/2)`` and the false-alarm probability of observing ``m`` matches is the
upper tail

    P(M >= m) = sum_{j = m}^{n} C(n, j) 2^-n.

:func:`binomial_log_sf` evaluates that tail in log space, as a ``logsumexp`` of
``scipy.special.gammaln`` log-pmf terms, so it stays exact (to float64 rounding of
the logarithm) far beyond where the probability itself underflows (``n = 4096``,
``m = n``: ``log10 P = -1233``). :func:`detection_from_bits` turns the counts into a
:class:`ChoDetection` with the decision at a requested false-alarm probability.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.special import gammaln, logsumexp

__all__ = [
    "ChoDetection",
    "binomial_log_sf",
    "binomial_log_sf_table",
    "binomial_threshold",
    "detection_from_bits",
    "log10_pfa_batch",
]

_LN10 = math.log(10.0)


def _check_n(n) -> int:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n must be a positive int, got {n!r}")
    return int(n)


def _check_p(p) -> float:
    p = float(p)
    if not 0.0 < p < 1.0:
        raise ValueError(f"p must lie in (0, 1), got {p}")
    return p


def _log_pmf(n: int, p: float) -> np.ndarray:
    j = np.arange(n + 1, dtype=np.float64)
    return (
        gammaln(n + 1.0)
        - gammaln(j + 1.0)
        - gammaln(n - j + 1.0)
        + j * math.log(p)
        + (n - j) * math.log1p(-p)
    )


def binomial_log_sf(m, n, p: float = 0.5) -> float:
    """Natural log of ``P(M >= m)`` for ``M ~ Binomial(n, p)``.

    ``m <= 0`` gives 0.0 (certain), ``m > n`` gives ``-inf``. Exact in log space:
    ``logsumexp`` of the log-pmf terms ``j = m..n``.
    """
    n = _check_n(n)
    p = _check_p(p)
    m = int(m)
    if m <= 0:
        return 0.0
    if m > n:
        return -math.inf
    return float(min(0.0, logsumexp(_log_pmf(n, p)[m:])))


def binomial_log_sf_table(n, p: float = 0.5) -> np.ndarray:
    """``t[m] = log P(M >= m)`` for ``m = 0 .. n + 1`` (``t[0] = 0``, ``t[n + 1] = -inf``)."""
    n = _check_n(n)
    p = _check_p(p)
    rev = np.logaddexp.accumulate(_log_pmf(n, p)[::-1])[::-1]
    out = np.concatenate([np.minimum(rev, 0.0), [-np.inf]])
    out[0] = 0.0
    return out


def binomial_threshold(n, pfa: float, p: float = 0.5) -> int:
    """Smallest ``m`` with ``P(M >= m) <= pfa``: decide "watermarked" when matches >= m.

    The attained false-alarm probability ``P(M >= m)`` is at most ``pfa`` (the binomial
    is discrete, so usually below it); ``n + 1`` when even ``m = n`` is too likely.
    """
    pfa = float(pfa)
    if not 0.0 < pfa < 1.0:
        raise ValueError(f"pfa must lie in (0, 1), got {pfa}")
    table = binomial_log_sf_table(n, p)
    return int(np.flatnonzero(table <= math.log(pfa))[0])


@dataclass(frozen=True)
class ChoDetection:
    """Zero-bit verdict of a multi-bit extractor, comparable with ``jaxmark.Detection``.

    Attributes:
        correlation: ``(2 n_matching - n_bits) / n_bits``, the correlation of the two bit
            strings as +-1 sequences, in [-1, 1].
        n_matching: extracted bits equal to the embedded ones.
        n_bits: payload length.
        pfa: false-alarm probability ``P(M >= n_matching)``, ``M ~ Binomial(n_bits, 1/2)``.
        log10_pfa: the same in log10, exact far into the tail (use ``-log10_pfa`` as the
            detection score: it is monotone in ``n_matching``).
        watermarked: ``pfa <= `` the requested false-alarm probability.
        ber: bit error rate ``1 - n_matching / n_bits``.
        threshold: the matches needed at the requested false-alarm probability.
    """

    correlation: float
    n_matching: int
    n_bits: int
    pfa: float
    log10_pfa: float
    watermarked: bool
    ber: float
    threshold: int

    def as_dict(self) -> dict:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


def _as_bits(bits, name: str) -> np.ndarray:
    a = np.asarray(bits)
    if a.ndim != 1 or a.size == 0:
        raise ValueError(f"{name} must be a non-empty 1-D array of bits, got shape {a.shape}")
    if a.dtype == bool:
        return a.astype(np.uint8)
    if not np.issubdtype(a.dtype, np.number) or not np.isin(a, (0, 1)).all():
        raise ValueError(f"{name} must hold only 0 and 1")
    return a.astype(np.uint8)


def detection_from_bits(extracted, embedded, pfa: float = 1e-9) -> ChoDetection:
    """Compare ``extracted`` with ``embedded`` (equal-length 0/1 arrays) at false alarm ``pfa``."""
    x = _as_bits(extracted, "extracted")
    y = _as_bits(embedded, "embedded")
    if x.shape != y.shape:
        raise ValueError(f"extracted has {x.size} bits, embedded {y.size}")
    pfa = float(pfa)
    if not 0.0 < pfa < 1.0:
        raise ValueError(f"pfa must lie in (0, 1), got {pfa}")
    n = int(x.size)
    m = int(np.count_nonzero(x == y))
    table = binomial_log_sf_table(n)
    log_p = float(table[m])
    threshold = int(np.flatnonzero(table <= math.log(pfa))[0])
    return ChoDetection(
        correlation=(2.0 * m - n) / n,
        n_matching=m,
        n_bits=n,
        pfa=math.exp(log_p),
        log10_pfa=log_p / _LN10,
        watermarked=bool(m >= threshold),
        ber=1.0 - m / n,
        threshold=threshold,
    )


def log10_pfa_batch(extracted, payloads) -> tuple[np.ndarray, np.ndarray]:
    """Matches and log10 Pfa of ``extracted`` (n,) against each row of ``payloads`` (B, n).

    The H0 batch of a multi-bit method: random payloads against the right key's
    extraction are exactly ``Binomial(n, 1/2)`` matches. Returns ``(n_matching (B,) int,
    log10_pfa (B,) float)``.
    """
    x = _as_bits(extracted, "extracted")
    y = np.asarray(payloads)
    if y.ndim != 2 or y.shape[1] != x.size:
        raise ValueError(f"payloads must have shape (B, {x.size}), got {y.shape}")
    if not np.isin(y, (0, 1)).all():
        raise ValueError("payloads must hold only 0 and 1")
    m = np.count_nonzero(y.astype(np.uint8) == x[None, :], axis=1)
    return m, binomial_log_sf_table(x.size)[m] / _LN10
