"""Sampling of the northern half of the reference spheroid; patch maps (eqs 20-22, 31-38).

The paper's grid, for :mod:`jaxmark.spheroidal.transform`; the scheme's analysis does not
sample on it (it integrates on the mesh's faces, :mod:`jaxmark.scheme.sampling`).

Every function ``U`` the scheme analyses is mirror symmetric, ``U(lam, -phi) = U(lam, phi)``
(eqs 20 and 38), so only the northern half ``phi > 0`` is sampled:

* ``t_j = sin(phi_j)``, ``j = 0 .. n_phi-1``: the positive half of the ``2 n_phi``-point
  Gauss-Legendre rule on ``[-1, 1]``, in increasing order (from the equator towards the pole),
  with the Gauss weights doubled, so that ``sum_j weights_j f(t_j) ~ int_{-1}^{1} f(t) dt`` for
  an even ``f`` (the weights sum to 2).  The rule is exact for mirror-symmetric polynomials of
  degree ``<= 4 n_phi - 1`` in ``t``.
* ``lam_k = 2 pi k / n_lambda``, ``k = 0 .. n_lambda-1`` (trapezoid rule, exact for
  trigonometric polynomials of degree ``< n_lambda``).

The surface element of the analysis is ``dOmega = cos(phi) dphi dlam = dt dlam``; the
hemisphere weights of ``dOmega`` at the nodes are :meth:`HemisphereGrid.point_weights`
(``weights / 2 * 2 pi / n_lambda``, summing to ``2 pi``).

Patch maps: a patch sampled at geodesic radius ``l`` in ``[0, L_M]`` and angle ``xi`` is put on
the northern half by ``phi = h(l) = pi/2 (1 - l / L_M)`` (eq. 34) and ``lam = xi``; the inverse is
``l = k(phi) = (1 - 2 phi / pi) L_M`` (eq. 32), with ``|phi|`` for the mirrored half (eq. 31).
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from jaxmark.kernel_cache import kernel

__all__ = ["HemisphereGrid", "hemisphere_grid", "patch_to_sphere", "sphere_to_patch"]

_TWO_PI = 2.0 * np.pi


class HemisphereGrid(NamedTuple):
    """Tensor grid on the northern hemisphere (a pytree: NamedTuples are JAX pytrees).

    Attributes:
        t: ``(n_phi,)`` nodes ``sin(phi_j)`` in ``(0, 1)``, increasing.
        phi: ``(n_phi,)`` latitudes ``arcsin(t_j)`` in ``(0, pi/2)``.
        weights: ``(n_phi,)`` Gauss-Legendre weights of the ``2 n_phi`` rule, doubled (sum 2).
        lam: ``(n_lambda,)`` longitudes ``2 pi k / n_lambda``.
    Grid values are laid out as ``values[j, k] = U(lam_k, phi_j)``.
    """

    t: jax.Array
    phi: jax.Array
    weights: jax.Array
    lam: jax.Array

    @property
    def n_phi(self) -> int:
        return self.t.shape[0]

    @property
    def n_lambda(self) -> int:
        return self.lam.shape[0]

    def mesh(self) -> tuple[jax.Array, jax.Array]:
        """``(lam, phi)`` of every node, each of shape ``(n_phi, n_lambda)``."""
        lam = jnp.broadcast_to(self.lam[None, :], (self.n_phi, self.n_lambda))
        phi = jnp.broadcast_to(self.phi[:, None], (self.n_phi, self.n_lambda))
        return lam, phi

    def point_weights(self) -> jax.Array:
        """Quadrature weights of ``dOmega`` on the hemisphere, ``(n_phi, n_lambda)``, sum 2 pi.

        With these, :func:`jaxmark.spheroidal.forward_points` on the grid's own nodes equals
        :func:`jaxmark.spheroidal.forward_grid`.
        """
        w = 0.5 * self.weights * (_TWO_PI / self.n_lambda)
        return jnp.broadcast_to(w[:, None], (self.n_phi, self.n_lambda))


def _legendre_pair(n: int, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(P_n(x), P_{n-1}(x))`` by the three-term recursion (n >= 1)."""
    p_prev, p = np.ones_like(x), x.copy()
    for k in range(2, n + 1):
        p_prev, p = p, ((2 * k - 1) * x * p - (k - 1) * p_prev) / k
    return p, p_prev


def _gauss_legendre_positive(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Positive nodes (increasing) and weights of the even ``n``-point Gauss-Legendre rule.

    numpy's ``leggauss`` weights are only good to a few 1e-13 at n = 128 (which shows as a
    1e-13 error in the discrete orthonormality); three Newton steps on ``P_n`` in float64 and
    ``w = 2 / ((1 - x^2) P_n'(x)^2)`` bring them to rounding level (~1e-15 relative).
    """
    x0, _ = np.polynomial.legendre.leggauss(n)
    x = np.sort(x0[x0 > 0])
    for _ in range(3):
        p, p_prev = _legendre_pair(n, x)
        dp = n * (p_prev - x * p) / ((1.0 - x) * (1.0 + x))
        x = x - p / dp
    p, p_prev = _legendre_pair(n, x)
    one_m_x2 = (1.0 - x) * (1.0 + x)
    dp = n * (p_prev - x * p) / one_m_x2  # keeping x P_n makes w insensitive to the root's rounding
    w = 2.0 / (one_m_x2 * dp * dp)
    return x, w


def hemisphere_grid(n_phi: int = 64, n_lambda: int = 128) -> HemisphereGrid:
    """Gauss-Legendre x uniform grid on the northern hemisphere (see the module docstring).

    Args:
        n_phi: number of latitude rings (half of the Gauss-Legendre rule's ``2 n_phi`` nodes).
        n_lambda: number of longitudes.

    Returns:
        :class:`HemisphereGrid` of float64 arrays.
    """
    n_phi = int(n_phi)
    n_lambda = int(n_lambda)
    if n_phi < 1 or n_lambda < 1:
        raise ValueError(f"need n_phi >= 1 and n_lambda >= 1, got {n_phi}, {n_lambda}")
    t, w = _gauss_legendre_positive(2 * n_phi)
    weights = 2.0 * w
    lam = _TWO_PI * np.arange(n_lambda) / n_lambda
    return HemisphereGrid(
        t=jnp.asarray(t),
        phi=jnp.asarray(np.arcsin(t)),
        weights=jnp.asarray(weights),
        lam=jnp.asarray(lam),
    )


@kernel
def patch_to_sphere(l: jax.Array, xi: jax.Array, L_M: float) -> tuple[jax.Array, jax.Array]:
    """Patch coordinates to the northern hemisphere (eq. 34 and ``lam = xi``, eq. 33).

    Args:
        l: geodesic radius in ``[0, L_M]`` (``l = 0`` is the patch centre, mapped to the pole).
        xi: angle around the centre (any real; reduced mod 2 pi).
        L_M: patch radius ``> 0``.

    Returns:
        ``(phi, lam)`` with ``phi = pi/2 (1 - l / L_M)`` and ``lam = xi mod 2 pi``.
    """
    l = jnp.asarray(l, dtype=jnp.float64)
    xi = jnp.asarray(xi, dtype=jnp.float64)
    phi = 0.5 * jnp.pi * (1.0 - l / L_M)
    lam = jnp.mod(xi, _TWO_PI)
    lam = jnp.where(lam >= _TWO_PI, lam - _TWO_PI, lam)
    return phi, lam


@kernel
def sphere_to_patch(phi: jax.Array, lam: jax.Array, L_M: float) -> tuple[jax.Array, jax.Array]:
    """Sphere coordinates to patch coordinates (eq. 32 and ``xi = lam``, eq. 31).

    Args:
        phi: latitude; ``|phi|`` is used, so the mirrored southern half maps like the north.
        lam: longitude (reduced mod 2 pi).
        L_M: patch radius ``> 0``.

    Returns:
        ``(l, xi)`` with ``l = L_M (1 - 2 |phi| / pi)`` and ``xi = lam mod 2 pi``.
    """
    phi = jnp.asarray(phi, dtype=jnp.float64)
    lam = jnp.asarray(lam, dtype=jnp.float64)
    l = L_M * (1.0 - jnp.abs(phi) * (2.0 / jnp.pi))
    xi = jnp.mod(lam, _TWO_PI)
    xi = jnp.where(xi >= _TWO_PI, xi - _TWO_PI, xi)
    return l, xi
