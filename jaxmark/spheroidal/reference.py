"""Slow, obvious numpy/scipy float64 reference of the harmonics and the transforms.

Used by the tests and the benchmark to hold the fast JAX code of
:mod:`jaxmark.spheroidal.legendre` and :mod:`jaxmark.spheroidal.transform` to ~1e-12.  Nothing
here is fast or differentiable; everything is explicit loops over ``(n, m)`` and plain sums.

* The harmonics come from ``scipy.special.sph_harm_y`` (orthonormal complex ``Y_nm`` with the
  Condon-Shortley phase) converted to the package's real 4-pi-normalized ``e_nm``::

      e_n0 = sqrt(4 pi) Y_n0,  e_nm = sqrt(8 pi) (-1)^m Re Y_nm,
      e_n,-m = sqrt(8 pi) (-1)^m Im Y_nm          (m > 0, theta = pi/2 - phi, azimuth lam).

* The Legendre functions come from ``scipy.special.assoc_legendre_p_all(norm=True)``, whose
  normalization is ``sqrt((2n+1)(n-m)!/(2(n+m)!))`` with the Condon-Shortley phase, so
  ``P*_nm = (-1)^m sqrt(2 (2 - delta_m0)) * scipy``.  scipy 1.17 returns wrong values at exactly
  ``t = +-1`` with ``norm=True`` (e.g. ``1/sqrt(2)`` for every degree at ``t = 1``), so those
  points are replaced by the closed form ``P*_n0(+-1) = (+-1)^n sqrt(2n+1)``, ``P*_nm(+-1) = 0``.
* Near the poles every float64 route is limited by the rounding of ``t = sin(phi)``: at n = 64
  scipy is off by up to ~1.3e-12 within 0.3 rad of a pole; :func:`assoc_legendre_longdouble`
  (the plain recursion in extended precision, from ``phi``) is the reference there.
* :func:`forward_grid_ref` mirrors the hemisphere samples onto the full sphere and applies the
  plain full-sphere quadrature ``(1/4pi) sum w dlam U e_nm`` to every ``(n, m)``: it checks the
  hemisphere folding of eq. 22 independently (its ``n + m`` odd entries come out ~1e-17,
  not exactly 0).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.special as sp

__all__ = [
    "assoc_legendre_longdouble",
    "assoc_legendre_ref",
    "forward_grid_ref",
    "forward_points_ref",
    "inverse_grid_ref",
    "real_harmonics_ref",
    "synthesize_points_ref",
]


def _sign(m: int) -> float:
    return -1.0 if m % 2 else 1.0


def assoc_legendre_ref(t: np.ndarray, n_max: int) -> np.ndarray:
    """``P*_nm(t)``, shape ``t.shape + (n_max+1, n_max+1)`` indexed ``[n, m]``, 0 for m > n."""
    t = np.asarray(t, dtype=np.float64)
    flat = t.ravel()
    raw = sp.assoc_legendre_p_all(n_max, n_max, flat, norm=True)[0]  # (N+1, 2N+1, T)
    out = np.zeros((flat.size, n_max + 1, n_max + 1))
    for n in range(n_max + 1):
        for m in range(n + 1):
            out[:, n, m] = _sign(m) * math.sqrt(2.0 * (2 - (m == 0))) * raw[n, m]
    at_pole = np.abs(flat) == 1.0
    if np.any(at_pole):
        out[at_pole] = 0.0
        for n in range(n_max + 1):
            out[at_pole, n, 0] = flat[at_pole] ** n * math.sqrt(2 * n + 1)
    return out.reshape(t.shape + (n_max + 1, n_max + 1))


def assoc_legendre_longdouble(phi: np.ndarray, n_max: int) -> np.ndarray:
    """``P*_nm(sin phi)`` by the plain recursion in ``np.longdouble``, from ``phi``.

    ``sin(phi)`` and ``cos(phi)`` are taken in extended precision (80-bit on x86-64), so this
    is free of the rounding of ``t = sin(phi)`` to float64 that limits every float64 route near
    the poles (scipy's included).  Returns ``np.longdouble``, shape ``phi.shape + (N+1, N+1)``.
    Meaningful only where ``np.finfo(np.longdouble).eps < 1e-18``.
    """
    ph = np.asarray(phi, dtype=np.longdouble)
    t = np.sin(ph)
    s = np.abs(np.cos(ph))
    one = np.longdouble(1)
    out = np.zeros(ph.shape + (n_max + 1, n_max + 1), dtype=np.longdouble)
    out[..., 0, 0] = one
    for m in range(n_max + 1):
        if m == 1:
            out[..., 1, 1] = np.sqrt(np.longdouble(3)) * s
        elif m > 1:
            out[..., m, m] = (
                np.sqrt(np.longdouble(2 * m + 1) / (2 * m)) * s * out[..., m - 1, m - 1]
            )
        for n in range(m + 1, n_max + 1):
            a = np.sqrt(np.longdouble((2 * n - 1) * (2 * n + 1)) / ((n - m) * (n + m)))
            out[..., n, m] = a * t * out[..., n - 1, m]
            if n - m >= 2:
                b = np.sqrt(
                    np.longdouble((2 * n + 1) * (n + m - 1) * (n - m - 1))
                    / ((n - m) * (n + m) * (2 * n - 3))
                )
                out[..., n, m] -= b * out[..., n - 2, m]
    return out


def real_harmonics_ref(lam: np.ndarray, phi: np.ndarray, n_max: int) -> np.ndarray:
    """``e_nm(lam, phi)`` from ``scipy.special.sph_harm_y``, shape ``(..., (n_max+1)**2)``."""
    lam, phi = np.broadcast_arrays(np.asarray(lam, np.float64), np.asarray(phi, np.float64))
    theta = 0.5 * np.pi - phi
    out = np.zeros(lam.shape + ((n_max + 1) ** 2,))
    for n in range(n_max + 1):
        y0 = sp.sph_harm_y(n, 0, theta, lam)
        out[..., n * n + n] = math.sqrt(4.0 * np.pi) * y0.real
        for m in range(1, n + 1):
            y = sp.sph_harm_y(n, m, theta, lam)
            out[..., n * n + n + m] = math.sqrt(8.0 * np.pi) * _sign(m) * y.real
            out[..., n * n + n - m] = math.sqrt(8.0 * np.pi) * _sign(m) * y.imag
    return out


def forward_grid_ref(grid, values: np.ndarray, n_max: int) -> np.ndarray:
    """Reference of ``forward_grid``: mirror to the full sphere, then the plain quadrature.

    Args:
        grid: a :class:`~jaxmark.spheroidal.grid.HemisphereGrid`.
        values: ``(n_phi, n_lambda)`` northern samples.
        n_max: maximum degree.
    """
    t = np.asarray(grid.t)
    w = np.asarray(grid.weights) / 2.0  # the undoubled Gauss weights of the 2 n_phi rule
    lam = np.asarray(grid.lam)
    values = np.asarray(values, dtype=np.float64)
    t_full = np.concatenate([-t[::-1], t])
    w_full = np.concatenate([w[::-1], w])
    v_full = np.concatenate([values[::-1], values], axis=0)  # U(lam, -phi) = U(lam, phi)
    phi_full = np.arcsin(t_full)
    e = real_harmonics_ref(lam[None, :], phi_full[:, None], n_max)  # (2J, K, n_coefs)
    dlam = 2.0 * np.pi / lam.size
    out = np.zeros((n_max + 1) ** 2)
    for f in range(out.size):
        total = 0.0
        for j in range(t_full.size):
            total += w_full[j] * dlam * np.sum(v_full[j] * e[j, :, f])
        out[f] = total / (4.0 * np.pi)
    return out


def inverse_grid_ref(grid, coeffs: np.ndarray, n_max: int) -> np.ndarray:
    """Reference of ``inverse_grid``: the double sum of eq. 13 on the northern grid."""
    lam = np.asarray(grid.lam)
    phi = np.asarray(grid.phi)
    return synthesize_points_ref(coeffs, lam[None, :], phi[:, None], n_max)


def forward_points_ref(
    lam: np.ndarray, phi: np.ndarray, weights: np.ndarray, values: np.ndarray, n_max: int
) -> np.ndarray:
    """Reference of ``forward_points``: ``(1/2pi) sum_p w_p U_p e_nm`` for n + m even, else 0."""
    lam = np.ravel(lam)
    phi = np.ravel(phi)
    wv = np.ravel(weights) * np.ravel(values)
    e = real_harmonics_ref(lam, phi, n_max)
    out = np.zeros((n_max + 1) ** 2)
    for n in range(n_max + 1):
        for m in range(-n, n + 1):
            if (n + m) % 2 == 0:
                f = n * n + n + m
                out[f] = np.sum(wv * e[:, f]) / (2.0 * np.pi)
    return out


def synthesize_points_ref(
    coeffs: np.ndarray, lam: np.ndarray, phi: np.ndarray, n_max: int
) -> np.ndarray:
    """Reference of ``synthesize_points``: ``sum_n sum_m u_nm e_nm(lam, phi)`` term by term."""
    coeffs = np.asarray(coeffs, dtype=np.float64)
    e = real_harmonics_ref(lam, phi, n_max)
    out = np.zeros(e.shape[:-1])
    for n in range(n_max + 1):
        for m in range(-n, n + 1):
            f = n * n + n + m
            out += coeffs[f] * e[..., f]
    return out
