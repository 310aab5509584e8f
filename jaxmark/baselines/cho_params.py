"""The parameters and the key material of Cho, Prost and Jung's baseline
(:mod:`jaxmark.baselines.cho2007`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

__all__ = ["CENTRES", "METHODS", "ChoKey", "ChoParams", "ChoWarning", "cho_key", "default_payload"]

METHODS = ("mean", "variance")
CENTRES = ("surface", "vertex")
_NEUTRAL = {"mean": 0.5, "variance": 1.0 / 3.0}
_KEY_DOMAIN = 0xC4072007  # fold_in constant of this baseline's stream


class ChoWarning(UserWarning):
    """A bin could not carry its bit (empty, or its target out of reach)."""


@dataclass(frozen=True)
class ChoParams:
    """Parameters of Cho et al.'s Methods I and II.

    Attributes:
        method: "mean" (Method I, shift the bin mean) or "variance" (Method II, change
            the bin second moment).
        n_bits: payload length N = number of bins (paper: 16-64; default 64).
        alpha: strength: the distance of the target statistic from its neutral value
            1/2 (I) or 1/3 (II); in (0, 1/2) for I, (0, 1/3) for II. Default 0.05.
        delta_k: step of the exponent k of the histogram mapping (default 0.001).
        max_iter: most steps of k per bin and pass (default 20,000; bit-1 steps also
            stop before k reaches 0).
        centre: "surface" (area-weighted surface centroid, default) or "vertex" (mean of
            the referenced vertices); see the module docstring.
        scramble: XOR the payload with a key-derived mask before embedding.
        max_passes: embedding passes about the re-computed centre (1 = the paper's one).
        pfa: false-alarm probability at which :func:`detect` decides (default 1e-9).
    """

    method: str = "mean"
    n_bits: int = 64
    alpha: float = 0.05
    delta_k: float = 0.001
    max_iter: int = 20_000
    centre: str = "surface"
    scramble: bool = True
    max_passes: int = 8
    pfa: float = 1e-9

    def __post_init__(self) -> None:
        def bad(name: str, why: str) -> None:
            raise ValueError(f"ChoParams.{name} {why}, got {getattr(self, name)!r}")

        def is_int(x) -> bool:
            return isinstance(x, (int, np.integer)) and not isinstance(x, bool)

        if self.method not in METHODS:
            bad("method", f"must be one of {METHODS}")
        if not is_int(self.n_bits) or self.n_bits < 1:
            bad("n_bits", "must be a positive int")
        if not isinstance(self.alpha, (int, float, np.floating)) or isinstance(self.alpha, bool):
            bad("alpha", "must be a number")
        limit = self.alpha_limit
        if not 0.0 < self.alpha < limit:
            bad("alpha", f"must lie in (0, {limit:.4g}) for method {self.method!r}")
        if not (isinstance(self.delta_k, (int, float, np.floating)) and 0 < self.delta_k < 1):
            bad("delta_k", "must lie in (0, 1)")
        if not is_int(self.max_iter) or self.max_iter < 1:
            bad("max_iter", "must be a positive int")
        if self.centre not in CENTRES:
            bad("centre", f"must be one of {CENTRES}")
        if not isinstance(self.scramble, (bool, np.bool_)):
            bad("scramble", "must be a bool")
        if not is_int(self.max_passes) or self.max_passes < 1:
            bad("max_passes", "must be a positive int")
        if not (isinstance(self.pfa, (int, float, np.floating)) and 0 < self.pfa < 1):
            bad("pfa", "must lie in (0, 1)")

    @property
    def alpha_limit(self) -> float:
        """Largest meaningful alpha: both targets ``c +- alpha`` inside (0, 1)."""
        return _NEUTRAL[self.method] if self.method in _NEUTRAL else math.inf

    @property
    def neutral(self) -> float:
        """The statistic of a uniform bin: 1/2 (mean, I) or 1/3 (second moment, II)."""
        return _NEUTRAL[self.method]

    def replace(self, **changes) -> ChoParams:
        return replace(self, **changes)


# --------------------------------------------------------------------------------------
# keys


class ChoKey:
    """Key material of one secret for this baseline (derive once, use many times).

    Made by :func:`cho_key`; holds the seed of the key's numpy stream and never shows it.
    """

    __slots__ = ("_words",)

    def __init__(self, words) -> None:
        self._words = tuple(int(w) for w in np.asarray(words, dtype=np.uint32).ravel())

    def streams(self, n_bits: int) -> tuple[np.ndarray, np.ndarray]:
        payload_seq, mask_seq = np.random.SeedSequence(self._words).spawn(2)
        payload = np.random.default_rng(payload_seq).integers(0, 2, n_bits, dtype=np.uint8)
        mask = np.random.default_rng(mask_seq).integers(0, 2, n_bits, dtype=np.uint8)
        return payload, mask

    def __repr__(self) -> str:
        return "ChoKey(<key>)"

    __str__ = __repr__


def cho_key(key) -> ChoKey:
    """Key material from a secret (``str``/``bytes``/``int``), a JAX PRNG key (typed, or raw
    uint32 (2,)), jaxmark's ``KeyStreams`` (its ``watermark`` stream) or a ChoKey.

    A secret goes through :func:`jaxmark.derive_key` (PBKDF2, the package's one key
    derivation); this baseline's stream is ``jax.random.fold_in(key, 0xC4072007)``, so it
    is independent of the streams jaxmark's own scheme draws from the same secret.
    """
    if isinstance(key, ChoKey):
        return key
    import jax

    from jaxmark.scheme.keys import KeyStreams, as_key

    base = key.watermark if isinstance(key, KeyStreams) else as_key(key)
    k = jax.random.fold_in(base, _KEY_DOMAIN)
    return ChoKey(np.asarray(jax.random.key_data(k), dtype=np.uint32))


def default_payload(key, n_bits: int = 64) -> np.ndarray:
    """The key's default payload: ``n_bits`` fair coins (uint8 0/1)."""
    if isinstance(n_bits, bool) or not isinstance(n_bits, (int, np.integer)) or n_bits < 1:
        raise ValueError(f"n_bits must be a positive int, got {n_bits!r}")
    return cho_key(key).streams(int(n_bits))[0]
