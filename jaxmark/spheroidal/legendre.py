"""Fully normalized associated Legendre functions and real surface harmonics (eq. 12).

Conventions (geodesy, "4-pi normalized", **no** Condon-Shortley phase):

* ``P*_nm(t) = sqrt((2 - delta_m0) (2n + 1) (n - m)! / (n + m)!) P_nm(t)`` with
  ``P_nm(t) = (1 - t^2)^(m/2) d^m/dt^m P_n(t)`` (no ``(-1)^m`` factor), for ``0 <= m <= n``.
* ``e_nm(lam, phi) = P*_n|m|(sin phi) cos(m lam)`` for ``m >= 0`` and
  ``e_nm(lam, phi) = P*_n|m|(sin phi) sin(|m| lam)`` for ``m < 0``.  Eq. 12 of the paper prints
  ``sin(-m lam)`` for ``m < 0``, which is the same thing as ``sin(|m| lam)``.
* Orthonormality: ``(1/4pi) * int_sphere e_nm e_kl cos(phi) dphi dlam = delta_nk delta_ml``
  (eq. 15 once the weight of eq. 14 is folded into the surface element, see the paper README).
* Parity (eq. 21): ``P*_nm(-t) = (-1)^(n+m) P*_nm(t)``, so ``e_nm`` is mirror symmetric in
  ``phi`` exactly when ``n + m`` is even.

Coefficient layout used everywhere in :mod:`jaxmark.spheroidal`: the flat index of ``(n, m)``
is ``n*n + n + m`` for ``0 <= n <= n_max`` and ``-n <= m <= n``; the length is
``(n_max + 1)**2``.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np

__all__ = [
    "assoc_legendre",
    "coef_index",
    "degrees_orders",
    "n_coefs",
    "real_harmonics",
    "symmetric_mask",
]


def coef_index(n: int, m: int) -> int:
    """Flat index ``n*n + n + m`` of the coefficient of degree ``n`` and order ``m``."""
    n = int(n)
    m = int(m)
    if n < 0 or abs(m) > n:
        raise ValueError(f"need 0 <= |m| <= n, got n={n}, m={m}")
    return n * n + n + m


def n_coefs(n_max: int) -> int:
    """Number of coefficients ``(n_max + 1)**2`` up to degree ``n_max``."""
    n_max = int(n_max)
    if n_max < 0:
        raise ValueError(f"n_max must be >= 0, got {n_max}")
    return (n_max + 1) ** 2


@functools.cache
def _degrees_orders(n_max: int) -> tuple[np.ndarray, np.ndarray]:
    n = np.concatenate([np.full(2 * k + 1, k, dtype=np.int64) for k in range(n_max + 1)])
    m = np.concatenate([np.arange(-k, k + 1, dtype=np.int64) for k in range(n_max + 1)])
    n.setflags(write=False)
    m.setflags(write=False)
    return n, m


def degrees_orders(n_max: int) -> tuple[np.ndarray, np.ndarray]:
    """Degrees ``n`` and orders ``m`` of the flat layout, two int arrays of length n_coefs."""
    n, m = _degrees_orders(int(n_max))
    return n.copy(), m.copy()


def symmetric_mask(n_max: int) -> np.ndarray:
    """Boolean array of length n_coefs: True where ``n + m`` is even (mirror-symmetric e_nm)."""
    n, m = _degrees_orders(int(n_max))
    return (n + m) % 2 == 0


@functools.cache
def _recursion_tables(n_max: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Coefficients of the fully normalized recursions, float64 numpy arrays.

    ``a[n, m]``, ``b[n, m]`` (shape (n_max+1, n_max+1), zero for m >= n) give
    ``P*_nm = a t P*_{n-1,m} - b P*_{n-2,m}`` for ``m < n``; ``f[n]`` gives the sectoral step
    ``P*_nn = f[n] s P*_{n-1,n-1}`` with ``s = sqrt(1 - t^2)`` (``f[0]`` is unused).
    """
    size = n_max + 1
    a = np.zeros((size, size))
    b = np.zeros((size, size))
    for n in range(1, size):
        for m in range(n):
            a[n, m] = np.sqrt((2.0 * n - 1) * (2 * n + 1) / ((n - m) * (n + m)))
            if n - m >= 2:
                b[n, m] = np.sqrt(
                    (2.0 * n + 1) * (n + m - 1) * (n - m - 1) / ((n - m) * (n + m) * (2 * n - 3))
                )
    f = np.zeros(size)
    if size > 1:
        f[1] = np.sqrt(3.0)
    for n in range(2, size):
        f[n] = np.sqrt((2.0 * n + 1) / (2 * n))
    return a, b, f


def _assoc_legendre_ts(t: jax.Array, s: jax.Array, n_max: int) -> jax.Array:
    """P*_nm from ``t = sin(phi)`` and ``s = cos(phi) >= 0`` given separately.

    Passing ``s`` directly (rather than ``sqrt(1 - t^2)``) keeps full accuracy near the poles and
    keeps the derivative finite there.  Returns shape ``t.shape + (n_max+1, n_max+1)``.
    The recursion runs as a ``lax.scan`` over the degree with all orders at once, so the compile
    time does not grow with ``n_max``.
    """
    a, b, f = _recursion_tables(n_max)
    size = n_max + 1
    t = jnp.asarray(t, dtype=jnp.float64)
    s = jnp.asarray(s, dtype=jnp.float64)
    t, s = jnp.broadcast_arrays(t, s)
    te = t[..., None]
    onehot = np.eye(size)
    p0 = jnp.broadcast_to(jnp.asarray(onehot[0]), t.shape + (size,))  # P*_00 = 1
    if n_max == 0:
        return p0[..., None, :]
    sect0 = jnp.ones_like(t)

    def step(carry, xs):
        p1, p2, sect = carry  # rows n-1, n-2 and P*_{n-1,n-1}
        a_n, b_n, f_n, e_n = xs
        sect = f_n * s * sect
        p = a_n * te * p1 - b_n * p2 + e_n * sect[..., None]
        return (p, p1, sect), p

    xs = (
        jnp.asarray(a[1:]),
        jnp.asarray(b[1:]),
        jnp.asarray(f[1:]),
        jnp.asarray(onehot[1:]),
    )
    _, rows = jax.lax.scan(step, (p0, jnp.zeros_like(p0), sect0), xs)
    rows = jnp.moveaxis(rows, 0, -2)  # (..., n_max, size)
    return jnp.concatenate([p0[..., None, :], rows], axis=-2)


@functools.partial(jax.jit, static_argnames="n_max")
def assoc_legendre(t: jax.Array, n_max: int) -> jax.Array:
    """Fully normalized associated Legendre functions ``P*_nm(t)`` (no Condon-Shortley phase).

    Args:
        t: array of shape ``(...)`` with values in ``[-1, 1]`` (``t = sin(phi)``).
        n_max: maximum degree (static).

    Returns:
        float64 array of shape ``(..., n_max+1, n_max+1)`` indexed ``[n, m]``, zero for
        ``m > n``.  Standard stable recursion: sectoral
        ``P*_mm = sqrt((2m+1)/(2m)) sqrt(1-t^2) P*_{m-1,m-1}`` (``P*_11 = sqrt(3) sqrt(1-t^2)``),
        then the three-term recursion in ``n``.  Accurate to ~1e-14 absolute for n_max <= 64.
        ``sqrt(1 - t^2)`` is evaluated as ``sqrt((1-t)(1+t))``; its derivative is infinite
        at ``t = +-1``: use :func:`real_harmonics` (which takes ``phi``) for gradients there.
    """
    t = jnp.asarray(t, dtype=jnp.float64)
    s = jnp.sqrt(jnp.maximum((1.0 - t) * (1.0 + t), 0.0))
    return _assoc_legendre_ts(t, s, n_max)


@functools.cache
def _flat_gather(n_max: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    n, m = _degrees_orders(n_max)
    return n, np.abs(m), m >= 0


def _legendre_phi(phi: jax.Array, n_max: int) -> jax.Array:
    phi = jnp.asarray(phi, dtype=jnp.float64)
    # |cos(phi)|: phi is meant to lie in [-pi/2, pi/2]; abs() keeps s >= 0 for stray inputs.
    return _assoc_legendre_ts(jnp.sin(phi), jnp.abs(jnp.cos(phi)), n_max)


@functools.partial(jax.jit, static_argnames="n_max")
def real_harmonics(lam: jax.Array, phi: jax.Array, n_max: int) -> jax.Array:
    """Real surface harmonics ``e_nm(lam, phi)`` of eq. 12 in the flat layout.

    Args:
        lam: longitudes, shape broadcastable with ``phi``.
        phi: latitudes in ``[-pi/2, pi/2]`` (``t = sin(phi)``).
        n_max: maximum degree (static).

    Returns:
        float64 array of shape ``broadcast(lam, phi).shape + (n_coefs(n_max),)``; entry
        ``n*n + n + m`` is ``P*_n|m|(sin phi) cos(m lam)`` (m >= 0) or
        ``P*_n|m|(sin phi) sin(|m| lam)`` (m < 0).  4-pi orthonormal.
    """
    lam = jnp.asarray(lam, dtype=jnp.float64)
    phi = jnp.asarray(phi, dtype=jnp.float64)
    lam, phi = jnp.broadcast_arrays(lam, phi)
    p = _legendre_phi(phi, n_max)  # (..., N, N)
    n_idx, m_abs, m_pos = _flat_gather(n_max)
    ml = lam[..., None] * np.arange(n_max + 1, dtype=np.float64)
    trig = jnp.where(m_pos, jnp.cos(ml)[..., m_abs], jnp.sin(ml)[..., m_abs])
    return p[..., n_idx, m_abs] * trig
