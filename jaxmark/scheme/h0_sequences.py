"""Random watermark sequences for the H0 protocol of Sec. V (many keys per patch group).

:class:`RandomWatermarks` stands for B sequences of shape (K, n_coef) without holding
them: each entry is a counter-based SplitMix64 hash of (seed, sequence, patch, flat
index), so it does not depend on how a computation is blocked, and the batch kernel
(:mod:`.batch_detection`) generates only the entries it needs, block by block. This
is a statistical generator, not a keyed cipher: embedding uses
:func:`jaxmark.scheme.keys.watermark_sequence`.
"""

from __future__ import annotations

import dataclasses
import functools

import jax
import jax.numpy as jnp
import numpy as np

from jaxmark.kernel_cache import kernel
from jaxmark.scheme import keys as _keys

__all__ = [
    "SEQUENCE_STEP",
    "RandomWatermarks",
    "bits_to_w",
    "entry_offsets",
    "mix64",
    "random_watermarks",
]

_GAMMA = np.uint64(0x9E3779B97F4A7C15)  # SplitMix64 Weyl increment
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)
SEQUENCE_STEP = np.uint64((int(_GAMMA) << 32) % (1 << 64))  # 2^32 * gamma mod 2^64


def mix64(z):
    z = (z ^ (z >> np.uint64(30))) * _MIX1
    z = (z ^ (z >> np.uint64(27))) * _MIX2
    return z ^ (z >> np.uint64(31))


def bits_to_w(bits):
    """Top 53 bits -> u in [0, 1) -> w = 2u - 1 in [-1, 1) (exact in float64)."""
    u = (bits >> np.uint64(11)).astype(jnp.float64) * (2.0**-53)
    return 2.0 * u - 1.0


def entry_offsets(seed, patch, flat):
    """seed + (patch * 2^16 + flat + 1) * gamma (uint64, wraps): the per-entry part."""
    k = (patch.astype(jnp.uint64) << np.uint64(16)) + flat.astype(jnp.uint64) + np.uint64(1)
    return seed + k * _GAMMA


def _sequence_w(seed, b, offsets):
    """w[b, e] for sequence indices b (B,) and entry offsets (E,): shape (B, E)."""
    state = b.astype(jnp.uint64)[:, None] * SEQUENCE_STEP + offsets[None, :]
    return bits_to_w(mix64(state))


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


@functools.partial(kernel, static_argnums=(2, 3, 4))
def _materialize(seed, start, count, n_patches, n_max):
    n_coef = (n_max + 1) ** 2
    patch = jnp.repeat(jnp.arange(n_patches), n_coef)
    flat = jnp.tile(jnp.arange(n_coef), n_patches)
    offsets = entry_offsets(seed, patch, flat)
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
    key = _keys.as_key(key)
    words = jax.random.bits(key, (2,), dtype=jnp.uint32).astype(jnp.uint64)
    seed = (words[0] << np.uint64(32)) | words[1]
    return RandomWatermarks(seed, int(B), int(K), int(n_max))
