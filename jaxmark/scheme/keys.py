"""Private keys: key derivation, named random streams, watermark sequences (Sec. IV.D).

The paper's private key drives every pseudo-random choice of a session (patch
centres and sizes, the reference spheroid, the watermark w^i_nm of eq. 49 and
the strengths c_nm). Here:

* :func:`derive_key` turns a secret (``str``, ``bytes`` or ``int``) into a JAX
  PRNG key through PBKDF2-HMAC-SHA256 (``hashlib.pbkdf2_hmac``), salt
  ``b"jaxmark-v1"``, 100,000 iterations, 8 bytes of output; the 8 bytes, read
  as two big-endian uint32 words, are the data of a ``threefry2x32`` key.
  ``str`` is encoded as UTF-8, ``int`` as its decimal string (``-5`` ->
  ``b"-5"``). Empty secrets, ``bool`` and any other type are refused with a
  one-line error that never contains the secret.
* :func:`key_streams` splits a key into NAMED independent streams by
  ``jax.random.fold_in(key, i)`` with fixed integers, in this order:
  ``centres = 0, radii = 1, reference = 2, watermark = 3, strengths = 4``.
  fold_in (rather than split) means a stream added later gets a new integer
  and never changes the existing ones.
* :func:`watermark_sequence` draws w uniform in [-1, 1) for the K patches from
  the ``watermark`` stream, in the package's coefficient layout.

Coefficient layout: a patch holds (n_max + 1)^2 coefficients, the one of
degree n and order m (-n <= m <= n) at flat index n*n + n + m. Only n + m even
entries are used (mirror symmetry of eq. 38) and (0, 0) is never watermarked
(Sec. IV.C): :func:`watermark_mask` is True exactly on the used entries, L_0 of
eq. 39 restricted to n + m even.

No key material is ever printed: :class:`KeyStreams` has a repr that shows
the stream names only.
"""

from __future__ import annotations

import hashlib
from functools import partial
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from jaxmark.kernel_cache import kernel
from jaxmark.spheroidal.legendre import degrees_orders, n_coefs, symmetric_mask

__all__ = [
    "KDF_SALT",
    "KDF_ITERATIONS",
    "STREAM_NAMES",
    "KeyStreams",
    "derive_key",
    "as_key",
    "key_streams",
    "watermark_sequence",
    "n_coefficients",
    "degree_order",
    "watermark_mask",
    "full_layout",
]

KDF_SALT = b"jaxmark-v1"
KDF_ITERATIONS = 100_000
STREAM_NAMES = ("centres", "radii", "reference", "watermark", "strengths")


# ---------------------------------------------------------------------------
# Layout helpers
# ---------------------------------------------------------------------------


def n_coefficients(n_max: int) -> int:
    """(n_max + 1)^2, the length of one patch's flat coefficient array
    (:func:`jaxmark.spheroidal.legendre.n_coefs`, with the key streams' check of n_max)."""
    return n_coefs(_check_n_max(n_max))


def degree_order(n_max: int) -> tuple[np.ndarray, np.ndarray]:
    """Degree n and order m of every flat index (numpy int64 arrays, shape (n_coef,)):
    :func:`jaxmark.spheroidal.legendre.degrees_orders`, the one layout of the package."""
    return degrees_orders(_check_n_max(n_max))


def watermark_mask(n_max: int) -> np.ndarray:
    """Boolean (n_coef,): True on the watermarked entries, n >= 1 and n + m even
    (:func:`jaxmark.spheroidal.legendre.symmetric_mask` without the DC term)."""
    mask = symmetric_mask(_check_n_max(n_max))
    mask[0] = False
    return mask


def full_layout(values, rows, n_coef: int):
    """Per-patch values on the analysed entries, (K, len(rows)), scattered into the
    full flat layout (K, n_coef), zero elsewhere: the one conversion between the
    kernels' compact rows and the coefficient arrays the scheme stores. numpy in,
    numpy out; a JAX array (or tracer) in, JAX out."""
    if isinstance(values, jax.Array):
        out = jnp.zeros((values.shape[0], n_coef), dtype=values.dtype)
        return out.at[:, rows].set(values)
    values = np.asarray(values)
    out = np.zeros((values.shape[0], n_coef), dtype=values.dtype)
    out[:, rows] = values
    return out


def _check_n_max(n_max) -> int:
    if isinstance(n_max, bool) or not isinstance(n_max, (int, np.integer)) or n_max < 0:
        raise ValueError(f"n_max must be a non-negative int, got {n_max!r}")
    return int(n_max)


# ---------------------------------------------------------------------------
# Keys
# ---------------------------------------------------------------------------


def _secret_bytes(secret) -> bytes:
    if isinstance(secret, bool):
        raise TypeError("secret must be str, bytes or int, not bool")
    if isinstance(secret, (bytes, bytearray, memoryview)):
        data = bytes(secret)
    elif isinstance(secret, str):
        data = secret.encode("utf-8")
    elif isinstance(secret, (int, np.integer)):
        data = str(int(secret)).encode("ascii")
    else:
        raise TypeError(f"secret must be str, bytes or int, not {type(secret).__name__}")
    if len(data) == 0:
        raise ValueError("secret must not be empty")
    return data


def derive_key(secret: str | bytes | int) -> jax.Array:
    """Derive a JAX PRNG key (typed ``threefry2x32`` key, shape ()) from a secret.

    PBKDF2-HMAC-SHA256, salt ``KDF_SALT``, ``KDF_ITERATIONS`` iterations, 8
    bytes -> two big-endian uint32 words -> ``jax.random.wrap_key_data``.
    Deterministic across machines. Raises TypeError (wrong type, bool
    included) or ValueError (empty); the messages never contain the secret.
    """
    data = _secret_bytes(secret)
    raw = hashlib.pbkdf2_hmac("sha256", data, KDF_SALT, KDF_ITERATIONS, dklen=8)
    words = np.frombuffer(raw, dtype=">u4").astype(np.uint32)
    return jax.random.wrap_key_data(jax.device_put(words), impl="threefry2x32")


class KeyStreams(NamedTuple):
    """Independent PRNG keys of one session, one per named use (see module docstring).

    Fields (each a typed JAX key of shape ()), with their fold_in integers:
    ``centres`` (0), ``radii`` (1), ``reference`` (2), ``watermark`` (3),
    ``strengths`` (4). The repr never shows key data.
    """

    centres: jax.Array
    radii: jax.Array
    reference: jax.Array
    watermark: jax.Array
    strengths: jax.Array

    def __repr__(self) -> str:
        return "KeyStreams(" + ", ".join(f"{n}=<key>" for n in self._fields) + ")"

    __str__ = __repr__


def as_key(key) -> jax.Array:
    """``key`` as a typed JAX PRNG key: a typed key of shape (), a raw uint32[2] key, or a
    secret (str, bytes, int), which goes through :func:`derive_key`."""
    if isinstance(key, (str, bytes, bytearray, memoryview, int, np.integer)) and not isinstance(
        key, bool
    ):
        return derive_key(key)
    if isinstance(key, jax.Array) and jnp.issubdtype(key.dtype, jax.dtypes.prng_key):
        if key.shape != ():
            raise ValueError(f"expected a single PRNG key, got key array of shape {key.shape}")
        return key
    arr = jnp.asarray(key)
    if arr.dtype == jnp.uint32 and arr.shape == (2,):
        return jax.random.wrap_key_data(arr, impl="threefry2x32")
    raise TypeError(
        f"key must be a JAX PRNG key, a raw uint32[2] key or a secret, not {type(key).__name__}"
    )


def key_streams(key) -> KeyStreams:
    """Split ``key`` into the named streams: stream i = ``jax.random.fold_in(key, i)``.

    ``key`` is a typed JAX key of shape (), a raw uint32[2] key (``jax.random.PRNGKey``)
    or a secret, which is passed through :func:`derive_key` first.
    """
    return KeyStreams(*_fold_streams(as_key(key)))


@kernel
def _fold_streams(key):
    """The streams of :func:`key_streams`, one compiled kernel."""
    return tuple(jax.random.fold_in(key, i) for i in range(len(STREAM_NAMES)))


def watermark_sequence(streams: KeyStreams, n_patches: int, n_max: int) -> jax.Array:
    """Watermark w^i_nm, uniform in [-1, 1), float64 of shape (n_patches, (n_max+1)^2).

    Drawn by ``jax.random.uniform(streams.watermark, (K, n_coef), minval=-1,
    maxval=1)``; entries with n + m odd and the (0, 0) entry are then set to 0
    (:func:`watermark_mask`).
    """
    if not isinstance(streams, KeyStreams):
        raise TypeError("streams must be a KeyStreams (see key_streams)")
    if isinstance(n_patches, bool) or not isinstance(n_patches, (int, np.integer)) or n_patches < 1:
        raise ValueError(f"n_patches must be a positive int, got {n_patches!r}")
    return _sequence(streams.watermark, jax.device_put(watermark_mask(n_max)), int(n_patches))


@partial(kernel, static_argnums=2)
def _sequence(key, mask, n_patches):
    """The draw and the mask of :func:`watermark_sequence`, one compiled kernel."""
    w = jax.random.uniform(
        key, (n_patches, mask.shape[0]), dtype=jnp.float64, minval=-1.0, maxval=1.0
    )
    return jnp.where(mask, w, 0.0)
