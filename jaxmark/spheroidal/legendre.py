"""Fully normalized associated Legendre functions and real surface harmonics (eq. 12).

Conventions (geodesy, "4-pi normalized", **no** Condon-Shortley phase):

* ``P*_nm(t) = sqrt((2 - delta_m0) (2n + 1) (n - m)! / (n + m)!) P_nm(t)`` with
  ``P_nm(t) = (1 - t^2)^(m/2) d^m/dt^m P_n(t)`` (no ``(-1)^m`` factor), for ``0 <= m <= n``.
* ``e_nm(lam, phi) = P*_n|m|(sin phi) cos(m lam)`` for ``m >= 0`` and
  ``e_nm(lam, phi) = P*_n|m|(sin phi) sin(|m| lam)`` for ``m < 0``.  Eq. 12 of the paper prints
  ``sin(-m lam)`` for ``m < 0``, which is the same thing as ``sin(|m| lam)``.
* Orthonormality: ``(1/4pi) * int_sphere e_nm e_kl cos(phi) dphi dlam = delta_nk delta_ml``
  (eq. 15 once the weight of eq. 14 is folded into the surface element).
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

from jaxmark.kernel_cache import kernel

__all__ = [
    "assoc_legendre",
    "assoc_legendre_unrolled",
    "coef_index",
    "degrees_orders",
    "n_coefs",
    "real_harmonics",
    "recursion_coefficients",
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
def recursion_coefficients(n_max: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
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


_recursion_tables = recursion_coefficients  # the name the scan below has always used


def assoc_legendre_unrolled(t, s, n_max: int) -> dict[tuple[int, int], object]:
    """P*_nm for 0 <= m <= n <= n_max as a dict ``{(n, m): array}``, the standard
    fully normalized recursion (the coefficients of :func:`recursion_coefficients`)
    unrolled over (n, m) in Python.

    ``t = sin(phi)`` and ``s = cos(phi)`` are numpy or JAX arrays (only products and
    differences are taken, so either works, traced or not). Where the scan of
    :func:`assoc_legendre` keeps the compile time flat in n_max, this form lets XLA
    fuse a small n_max's recursion into one pass over the points, and lets a caller
    take only the (n, m) it needs. ``s = 1`` gives the polynomial part P*_nm / s^m.
    """
    a, b, f = recursion_coefficients(int(n_max))
    p = {(0, 0): np.ones_like(t) if isinstance(t, np.ndarray) else jnp.ones_like(t)}
    for m in range(1, n_max + 1):
        p[(m, m)] = f[m] * s * p[(m - 1, m - 1)]
    for m in range(n_max + 1):
        if m + 1 <= n_max:
            p[(m + 1, m)] = a[m + 1, m] * t * p[(m, m)]
        for n in range(m + 2, n_max + 1):
            p[(n, m)] = a[n, m] * t * p[(n - 1, m)] - b[n, m] * p[(n - 2, m)]
    return p


@functools.cache
def _parity(n_max: int) -> np.ndarray:
    """``(-1)^(n+m)`` as an (n_max+1, n_max+1) float array (eq. 21)."""
    n = np.arange(n_max + 1)
    return np.where((n[:, None] + n[None, :]) % 2 == 0, 1.0, -1.0)


def _assoc_legendre_ts(
    t: jax.Array, s: jax.Array, n_max: int, d: jax.Array | None = None
) -> jax.Array:
    """P*_nm from ``t = sin(phi)``, ``s = cos(phi) >= 0`` and ``d = 1 - |t|`` given separately.

    Returns shape ``t.shape + (n_max+1, n_max+1)``.  Passing ``s`` directly (rather than
    ``sqrt(1 - t^2)``) keeps full accuracy near the poles and the derivative finite there.

    Near the poles ``P*_nm`` is very sensitive to ``|t|`` (``dP*_n0/dt ~ n^2/2 sqrt(2n+1)``):
    rounding ``sin(phi)`` to a float costs up to ~1e-12 at n = 64, so the recursion is written
    in terms of ``d = 1 - |t|`` there (default ``1 - |t|``, exact for ``|t| >= 1/2``;
    :func:`real_harmonics` passes ``s^2 / (1 + |t|)``, accurate to the last bit from ``phi``):

    * ``|t| <= 1/2``: the standard ``P_n = a t P_{n-1} - b P_{n-2}``;
    * ``|t| > 1/2``: ``P_n = a (P_{n-1} - d P_{n-1}) - b P_{n-2}`` (no rounded ``t``);
    * ``d < 0.01 / (n_max+1)^2`` (within ~0.14 / n_max rad of a pole), where ``d P_{n-1}`` falls
      below an ulp of ``P_{n-1}`` and would be rounded away at every step:
      ``P = A + B``, ``A`` the recursion at ``t = 1`` and ``B`` its (small, accurately carried)
      deviation ``B_n = a (B_{n-1} - d B_{n-1}) - b B_{n-2} - a d A_{n-1}``.

    The recursion runs on ``|t|``; the parity of eq. 21 restores the sign.  A ``lax.scan`` over
    the degree with all orders at once keeps the compile time flat in n_max.
    """
    a, b, f = _recursion_tables(n_max)
    size = n_max + 1
    t = jnp.asarray(t, dtype=jnp.float64)
    s = jnp.asarray(s, dtype=jnp.float64)
    t, s = jnp.broadcast_arrays(t, s)
    sgn = jnp.where(t < 0.0, -1.0, 1.0)  # constant for differentiation: d|t|/dt = sgn, also at 0
    at = sgn * t
    if d is None:
        d = 1.0 - at
    d = jnp.broadcast_to(jnp.asarray(d, dtype=jnp.float64), t.shape)
    near_pole = at > 0.5
    split = near_pole & (d < 0.01 / size**2)
    zero = jnp.zeros_like(d)
    te = jnp.where(near_pole, 1.0, at)[..., None]
    d_a = jnp.where(near_pole & ~split, d, zero)[..., None]  # d applied inside A
    d_b = jnp.where(split, d, zero)[..., None]  # d applied inside B and coupling A -> B
    onehot = np.eye(size)
    p0 = jnp.broadcast_to(jnp.asarray(onehot[0]), t.shape + (size,))  # P*_00 = 1
    if n_max == 0:
        return p0[..., None, :]
    sect0 = jnp.ones_like(t)
    z = jnp.zeros_like(p0)

    def step(carry, xs):
        a1, a2, b1, b2, sect = carry  # rows n-1 and n-2 of A and B, and P*_{n-1,n-1}
        a_n, b_n, f_n, e_n = xs
        sect = f_n * s * sect
        a_new = a_n * (te * a1 - d_a * a1) - b_n * a2 + e_n * sect[..., None]
        b_new = a_n * (b1 - d_b * b1) - b_n * b2 - a_n * (d_b * a1)
        return (a_new, a1, b_new, b1, sect), a_new + b_new

    xs = (
        jnp.asarray(a[1:]),
        jnp.asarray(b[1:]),
        jnp.asarray(f[1:]),
        jnp.asarray(onehot[1:]),
    )
    _, rows = jax.lax.scan(step, (p0, z, z, z, sect0), xs)
    rows = jnp.moveaxis(rows, 0, -2)  # (..., n_max, size)
    p = jnp.concatenate([p0[..., None, :], rows], axis=-2)
    parity = jnp.where((t < 0.0)[..., None, None], _parity(n_max), 1.0)
    return p * parity


@functools.partial(kernel, static_argnames="n_max")
def assoc_legendre(t: jax.Array, n_max: int) -> jax.Array:
    """Fully normalized associated Legendre functions ``P*_nm(t)`` (no Condon-Shortley phase).

    Args:
        t: array of shape ``(...)`` with values in ``[-1, 1]`` (``t = sin(phi)``).
        n_max: maximum degree (static).

    Returns:
        float64 array of shape ``(..., n_max+1, n_max+1)`` indexed ``[n, m]``, zero for
        ``m > n``.  Standard stable recursion: sectoral
        ``P*_mm = sqrt((2m+1)/(2m)) sqrt(1-t^2) P*_{m-1,m-1}`` (``P*_11 = sqrt(3) sqrt(1-t^2)``),
        then the three-term recursion in ``n``.  Absolute error below 5e-13 for n_max <= 64
        (measured against the same recursion in 80-bit precision; the values reach sqrt(2n+1)).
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


@functools.cache
def _dtheta_tables(n_max: int) -> tuple[np.ndarray, np.ndarray]:
    """``c1, c2`` with ``dP*_nm/dtheta = c1 P*_{n,m-1} - c2 P*_{n,m+1}`` (theta = pi/2 - phi).

    m = 0: ``-sqrt(n(n+1)/2) P*_n1``; m = 1: ``(sqrt(2n(n+1)) P*_n0 - sqrt((n-1)(n+2)) P*_n2)/2``;
    m >= 2: ``(sqrt((n+m)(n-m+1)) P*_{n,m-1} - sqrt((n-m)(n+m+1)) P*_{n,m+1})/2``.
    """
    size = n_max + 1
    c1 = np.zeros((size, size))
    c2 = np.zeros((size, size))
    for n in range(size):
        c2[n, 0] = np.sqrt(n * (n + 1) / 2.0)
        for m in range(1, n + 1):
            c1[n, m] = 0.5 * np.sqrt((2.0 if m == 1 else 1.0) * (n + m) * (n - m + 1))
            c2[n, m] = 0.5 * np.sqrt((n - m) * (n + m + 1.0))
    return c1, c2


@functools.partial(jax.custom_jvp, nondiff_argnums=(1,))
def _legendre_phi(phi: jax.Array, n_max: int) -> jax.Array:
    """``P*_nm(sin phi)``, shape ``phi.shape + (n_max+1, n_max+1)``, with a closed-form JVP.

    The derivative in ``phi`` comes from the table itself (:func:`_dtheta_tables`) rather than
    from differentiating the recursion: cheaper to compile and to run, finite at the poles.
    """
    phi = jnp.asarray(phi, dtype=jnp.float64)
    t = jnp.sin(phi)
    # |cos(phi)|: phi is meant to lie in [-pi/2, pi/2]; abs() keeps s >= 0 for stray inputs.
    s = jnp.abs(jnp.cos(phi))
    d = s * s / (1.0 + jnp.abs(t))  # 1 - |sin(phi)| without cancellation
    return _assoc_legendre_ts(t, s, n_max, d)


@_legendre_phi.defjvp
def _legendre_phi_jvp(n_max, primals, tangents):
    (phi,) = primals
    (phi_dot,) = tangents
    phi = jnp.asarray(phi, dtype=jnp.float64)
    p = _legendre_phi(phi, n_max)
    c1, c2 = _dtheta_tables(n_max)
    zero = jnp.zeros(p.shape[:-1] + (1,), p.dtype)
    p_minus = jnp.concatenate([zero, p[..., :-1]], axis=-1)  # P*_{n,m-1}
    p_plus = jnp.concatenate([p[..., 1:], zero], axis=-1)  # P*_{n,m+1}
    dp_dtheta = c1 * p_minus - c2 * p_plus
    # d/dphi = -d/dtheta; beyond |phi| = pi/2 the table is that of the mirrored latitude
    sign = jnp.where(jnp.cos(phi) < 0.0, 1.0, -1.0)
    scale = (sign * jnp.asarray(phi_dot, dtype=jnp.float64))[..., None, None]
    return p, dp_dtheta * scale


@functools.partial(kernel, static_argnames="n_max")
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
