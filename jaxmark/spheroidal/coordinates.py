"""Jacobi ellipsoidal coordinates ``(lam, phi, u)`` of the reference oblate spheroid (eqs 5-10).

The family of confocal oblate spheroids ``(x^2 + y^2)/(u^2 + eps^2) + z^2/u^2 = 1`` (eq. 3) has
focal distance ``eps = sqrt(alpha^2 - b^2) > 0``; the reference spheroid of semi-axes
``alpha, b`` is ``u = b``.  Forward map (eqs 5-7)::

    x = sqrt(u^2 + eps^2) cos(phi) cos(lam)
    y = sqrt(u^2 + eps^2) cos(phi) sin(lam)
    z = u sin(phi)

with ``lam`` in ``[0, 2 pi)``, ``phi`` in ``[-pi/2, pi/2]`` and ``u >= 0``.

The inverse (eqs 8-10) is evaluated without cancellation.  With ``A = r^2 - eps^2`` and
``C = sqrt(4 eps^2 z^2 + A^2)``, ``(C + A)(C - A) = 4 eps^2 z^2``, and::

    A >= 0:  u^2 = (A + C)/2,            sin^2(phi) = 2 z^2 / (A + C)
    A <  0:  u^2 = 2 eps^2 z^2/(C - A),  sin^2(phi) = (C - A)/(2 eps^2)

``cos^2(phi) = rho^2/(u^2 + eps^2)`` with ``rho = sqrt(x^2 + y^2)``, and
``phi = atan2(sgn(z) |sin(phi)|, |cos(phi)|)``, which equals
``atan2(z sqrt(u^2 + eps^2), u rho)`` wherever the latter is defined.

Singular sets and conventions:

* The focal disc ``z = 0, rho < eps`` is the degenerate spheroid ``u = 0``; a point on it is
  the limit of two points ``phi = +arccos(rho/eps)`` (from above) and ``-arccos(rho/eps)``
  (from below).  **Convention: on the disc (z = 0 or z = -0.0) phi >= 0**, i.e.
  ``phi = +arccos(rho/eps)``.  Off the disc, ``z = 0`` gives ``phi = 0``.
* On the z axis (``rho = 0``) ``phi = +-pi/2`` and ``lam = atan2(y, x)`` (0 at the origin).
* Accuracy: ``jacobi_to_cartesian(cartesian_to_jacobi(p))`` reproduces ``p`` to ~1e-15 of
  ``max(|p|, eps)``.  A point much closer to the origin than ``eps`` has ``phi`` close to
  ``+-pi/2`` with ``cos(phi) ~ rho / eps``, so its ``x, y`` are only resolved to ~1e-16 ``eps``
  (a limit of the coordinates in float64, not of the formulas).
* Derivatives are finite away from the focal disc, the focal circle ``z = 0, rho = eps`` and
  the z axis, where the coordinates themselves are not differentiable.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from jaxmark.kernel_cache import kernel

__all__ = ["cartesian_to_jacobi", "du_direction", "jacobi_to_cartesian"]

_TWO_PI = 2.0 * jnp.pi


#: Concrete point arrays are padded to one of a few lengths (see :func:`bucket_size`).
_MIN_BUCKET = 1024
#: From this many points on, XLA:CPU splits the kernel's loops across threads, and an odd
#: count then runs scalar loops (not vectorized ones), whose roundings differ from the
#: vectorized loops' in the last bit for about 1% of the points. Measured with jaxlib 0.10.2
#: on a 2-core x86-64 machine: the split starts at 10,923 points (3 x 10,923 > 2^15 inputs).
_SPLIT_MIN = 10_923
#: What the padding rows hold: a point off the focal disc and the axis (finite everywhere).
_PAD_POINT = (1.0, 0.0, 0.0)


def bucket_size(n: int) -> int:
    """The padded length of ``n`` points, in the same class of XLA:CPU loops as ``n``.

    An even count, or an odd one under ``_SPLIT_MIN``, goes to the next power of two (at
    least ``_MIN_BUCKET``): the vectorized loops. An odd count from ``_SPLIT_MIN`` on goes
    to the next ``2^k - 1``: the split, scalar loops. So the padded kernel computes every
    point with the same instructions as the unpadded one did (bit-identical; checked for
    counts from 1,000 to 250,000 on the 2-core machine), and there are at most two
    compiled shapes for each doubling of the count.
    """
    n = int(n)
    if n % 2 and n >= _SPLIT_MIN:
        return (1 << n.bit_length()) - 1  # the smallest 2^k - 1 >= n (n odd)
    return max(_MIN_BUCKET, 1 << max(n - 1, 0).bit_length())


def cartesian_to_jacobi(xyz: jax.Array, eps: float) -> tuple[jax.Array, jax.Array, jax.Array]:
    """Cartesian points to Jacobi ellipsoidal coordinates (eqs 8-10, stable form).

    Args:
        xyz: array of shape ``(..., 3)``.
        eps: focal distance ``sqrt(alpha^2 - b^2) > 0`` (scalar or broadcastable to ``(...)``).

    Returns:
        ``(lam, phi, u)``, each of shape ``(...)``: ``lam`` in ``[0, 2 pi)``, ``phi`` in
        ``[-pi/2, pi/2]`` (``phi >= 0`` on the focal disc), ``u >= 0``.

    Concrete points (not traced) with a scalar ``eps`` go through one compiled kernel per
    :func:`bucket_size` of their count, not one per count: they are padded with
    ``_PAD_POINT`` and the result sliced back (the map is elementwise), so a mesh of a
    vertex count not seen before finds the kernel in the persistent compilation cache.
    Traced points (under ``jit``, ``grad``, ``vmap``) are not padded.
    """
    if isinstance(xyz, jax.core.Tracer) or isinstance(eps, jax.core.Tracer) or np.ndim(eps):
        return _cartesian_to_jacobi(xyz, eps)
    points = np.asarray(xyz, dtype=np.float64)
    if points.ndim < 1 or points.shape[-1] != 3 or points.size == 0:
        return _cartesian_to_jacobi(xyz, eps)
    shape = points.shape[:-1]
    flat = points.reshape(-1, 3)
    n = flat.shape[0]
    padded = np.empty((bucket_size(n), 3))
    padded[:n] = flat
    padded[n:] = _PAD_POINT
    out = _cartesian_to_jacobi(padded, eps)
    # Sliced in NumPy and put back with device_put: slicing a jax.Array, or jnp.asarray
    # of a NumPy array (lax.stage), would each compile a kernel per count.
    return tuple(jax.device_put(np.asarray(a)[:n].reshape(shape)) for a in out)


@kernel
def _cartesian_to_jacobi(xyz: jax.Array, eps: float) -> tuple[jax.Array, jax.Array, jax.Array]:
    """The kernel of :func:`cartesian_to_jacobi` (one compilation per shape)."""
    xyz = jnp.asarray(xyz, dtype=jnp.float64)
    eps = jnp.asarray(eps, dtype=jnp.float64)
    x, y, z = xyz[..., 0], xyz[..., 1], xyz[..., 2]
    rho2 = x * x + y * y
    eps2 = eps * eps
    a = rho2 + z * z - eps2
    two_ez = 2.0 * eps * z
    c = jnp.sqrt(two_ez * two_ez + a * a)
    pos = a >= 0.0
    c_plus = a + c  # >= 0, no cancellation when a >= 0
    c_minus = c - a  # > 0, no cancellation when a < 0
    safe_plus = jnp.where(pos & (c_plus > 0.0), c_plus, 1.0)
    safe_minus = jnp.where(pos, 1.0, c_minus)
    u2 = jnp.where(pos, 0.5 * c_plus, 2.0 * eps2 * z * z / safe_minus)
    sin2 = jnp.where(
        pos, jnp.where(c_plus > 0.0, 2.0 * z * z / safe_plus, 0.0), c_minus / (2 * eps2)
    )
    cos2 = rho2 / (u2 + eps2)
    u = _safe_sqrt(u2)
    sgn = jnp.where(z >= 0.0, 1.0, -1.0)  # z = +-0 -> +1: phi >= 0 on the focal disc
    phi = jnp.arctan2(sgn * _safe_sqrt(sin2), _safe_sqrt(cos2))
    lam = jnp.arctan2(y, x)
    lam = jnp.where(lam < 0.0, lam + _TWO_PI, lam)
    lam = jnp.where(lam >= _TWO_PI, lam - _TWO_PI, lam)  # -tiny + 2pi may round to 2pi
    return lam, phi, u


def _safe_sqrt(v: jax.Array) -> jax.Array:
    """sqrt with a zero (not NaN) derivative at v = 0 and v clipped at 0."""
    pos = v > 0.0
    return jnp.where(pos, jnp.sqrt(jnp.where(pos, v, 1.0)), 0.0)


@kernel
def jacobi_to_cartesian(lam: jax.Array, phi: jax.Array, u: jax.Array, eps: float) -> jax.Array:
    """Jacobi ellipsoidal coordinates to Cartesian points (eqs 5-7).

    Args:
        lam, phi, u: arrays broadcastable to a common shape ``(...)``.
        eps: focal distance ``> 0``.

    Returns:
        float64 array of shape ``(..., 3)``.
    """
    lam = jnp.asarray(lam, dtype=jnp.float64)
    phi = jnp.asarray(phi, dtype=jnp.float64)
    u = jnp.asarray(u, dtype=jnp.float64)
    eps = jnp.asarray(eps, dtype=jnp.float64)
    big = jnp.sqrt(u * u + eps * eps)
    cp = jnp.cos(phi)
    x = big * cp * jnp.cos(lam)
    y = big * cp * jnp.sin(lam)
    z = u * jnp.sin(phi)
    x, y, z = jnp.broadcast_arrays(x, y, z)
    return jnp.stack([x, y, z], axis=-1)


@kernel
def du_direction(lam: jax.Array, phi: jax.Array, u: jax.Array, eps: float) -> jax.Array:
    """Derivative ``d xyz / du`` at fixed ``lam, phi``, shape ``(..., 3)``.

    ``(u / sqrt(u^2 + eps^2) cos(phi) cos(lam), u / sqrt(u^2 + eps^2) cos(phi) sin(lam),
    sin(phi))``; not a unit vector (its length is
    ``sqrt(u^2 + eps^2 sin^2 phi) / sqrt(u^2 + eps^2)``).
    """
    lam = jnp.asarray(lam, dtype=jnp.float64)
    phi = jnp.asarray(phi, dtype=jnp.float64)
    u = jnp.asarray(u, dtype=jnp.float64)
    eps = jnp.asarray(eps, dtype=jnp.float64)
    ratio = u / jnp.sqrt(u * u + eps * eps)
    cp = jnp.cos(phi)
    dx = ratio * cp * jnp.cos(lam)
    dy = ratio * cp * jnp.sin(lam)
    dz = jnp.sin(phi)
    dx, dy, dz = jnp.broadcast_arrays(dx, dy, dz)
    return jnp.stack([dx, dy, dz], axis=-1)
