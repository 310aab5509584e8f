"""Normalized Legendre functions and real harmonics (eq. 12) vs scipy and closed forms."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.special as sp

import jaxmark  # noqa: F401  (float64)
from jaxmark.spheroidal import (
    assoc_legendre,
    coef_index,
    degrees_orders,
    n_coefs,
    real_harmonics,
    symmetric_mask,
)
from jaxmark.spheroidal.reference import assoc_legendre_longdouble

# Points near +-1 where 1 - t*t is exact in float64 (t = 1 - k 2^-26 has t*t exact), so that
# scipy's sqrt(1 - t^2), which loses digits there, is exact too.
NEAR_POLES = np.array([1 - 2.0**-26, 1 - 3 * 2.0**-26, 1 - 2.0**-20, 1 - 2.0**-12])
T_TEST = np.concatenate([np.linspace(-1, 1, 401)[1:-1], NEAR_POLES, -NEAR_POLES, [0.0, 1e-300]])


def _scipy_pstar(t, n_max):
    """P*_nm from scipy: remove the Condon-Shortley phase and rescale the norm."""
    raw = sp.assoc_legendre_p_all(n_max, n_max, t, norm=True)[0]
    out = np.zeros(t.shape + (n_max + 1, n_max + 1))
    for n in range(n_max + 1):
        for m in range(n + 1):
            out[..., n, m] = (-1.0) ** m * math.sqrt(2.0 * (2 - (m == 0))) * raw[n, m]
    return out


def test_layout():
    assert n_coefs(0) == 1 and n_coefs(12) == 169
    n, m = degrees_orders(3)
    assert n.tolist() == [0, 1, 1, 1, 2, 2, 2, 2, 2, 3, 3, 3, 3, 3, 3, 3]
    assert m.tolist() == [0, -1, 0, 1, -2, -1, 0, 1, 2, -3, -2, -1, 0, 1, 2, 3]
    for k, (nn, mm) in enumerate(zip(*degrees_orders(9), strict=True)):
        assert coef_index(nn, mm) == k
    assert symmetric_mask(2).tolist() == [True, True, False, True, True, False, True, False, True]
    assert symmetric_mask(12).sum() == 91
    with pytest.raises(ValueError):
        coef_index(2, 3)
    # the returned arrays are copies: mutating them does not corrupt later calls
    n[:] = -1
    assert degrees_orders(3)[0][0] == 0


@pytest.mark.parametrize("n_max", [3, 64])
def test_assoc_legendre_against_scipy(n_max):
    p = np.asarray(assoc_legendre(T_TEST, n_max))
    assert p.shape == (T_TEST.size, n_max + 1, n_max + 1)
    ref = _scipy_pstar(T_TEST, n_max)
    assert np.max(np.abs(p - ref)) < 1e-12
    # exactly zero above the diagonal
    assert np.all(p[:, np.triu_indices(n_max + 1, 1)[0], np.triu_indices(n_max + 1, 1)[1]] == 0)


def test_assoc_legendre_at_the_poles():
    # closed form P*_n0(+-1) = (+-1)^n sqrt(2n+1), P*_nm(+-1) = 0 for m > 0
    n_max = 64
    t = T_TEST.copy()  # same shape as in the test above: no new compilation
    t[:2] = [1.0, -1.0]
    p = np.asarray(assoc_legendre(t, n_max))[:2]
    n = np.arange(n_max + 1)
    np.testing.assert_allclose(p[0, :, 0], np.sqrt(2 * n + 1), rtol=1e-13)
    np.testing.assert_allclose(p[1, :, 0], (-1.0) ** n * np.sqrt(2 * n + 1), rtol=1e-13)
    assert np.all(p[:, :, 1:] == 0.0)


def test_assoc_legendre_closed_forms():
    t = T_TEST
    s = np.sqrt((1 - t) * (1 + t))
    p = np.asarray(assoc_legendre(t, 3))
    closed = {
        (0, 0): np.ones_like(t),
        (1, 0): math.sqrt(3) * t,
        (1, 1): math.sqrt(3) * s,
        (2, 0): math.sqrt(5) * (3 * t * t - 1) / 2,
        (2, 1): math.sqrt(15) * t * s,
        (2, 2): math.sqrt(15) / 2 * s * s,
        (3, 0): math.sqrt(7) * (5 * t**3 - 3 * t) / 2,
        (3, 1): math.sqrt(21 / 8) * (5 * t * t - 1) * s,
        (3, 2): math.sqrt(105) / 2 * t * s * s,
        (3, 3): math.sqrt(35 / 8) * s**3,
    }
    for (n, m), val in closed.items():
        np.testing.assert_allclose(p[:, n, m], val, atol=1e-14, err_msg=f"P*_{n}{m}")


def test_real_harmonics_closed_forms(points):
    lam, phi = points
    e = np.asarray(real_harmonics(lam, phi, 12))
    c, s = np.cos(phi), np.sin(phi)
    closed = {
        (0, 0): np.ones_like(lam),
        (1, -1): math.sqrt(3) * c * np.sin(lam),
        (1, 0): math.sqrt(3) * s,
        (1, 1): math.sqrt(3) * c * np.cos(lam),
        (2, -2): math.sqrt(15) / 2 * c * c * np.sin(2 * lam),
        (2, -1): math.sqrt(15) * s * c * np.sin(lam),
        (2, 0): math.sqrt(5) * (3 * s * s - 1) / 2,
        (2, 1): math.sqrt(15) * s * c * np.cos(lam),
        (2, 2): math.sqrt(15) / 2 * c * c * np.cos(2 * lam),
    }
    for (n, m), val in closed.items():
        np.testing.assert_allclose(e[:, coef_index(n, m)], val, atol=1e-14, err_msg=f"e_{n},{m}")


@pytest.mark.parametrize("n_max", [12, 64])
def test_real_harmonics_against_sph_harm_y(n_max, points):
    lam, phi = points
    e = np.asarray(real_harmonics(lam, phi, n_max))
    # Within 0.3 rad of a pole scipy is off by up to ~1.3e-12 at n = 64 (it rounds
    # cos(theta) to float64; see test_real_harmonics_near_the_poles_in_extended_precision)
    keep = np.abs(phi) < 1.3 if n_max > 32 else np.ones(phi.shape, bool)
    lam, phi, e = lam[keep], phi[keep], e[keep]
    theta = np.pi / 2 - phi
    worst = 0.0
    for n in range(n_max + 1):
        worst = max(
            worst,
            np.max(
                np.abs(
                    e[:, n * n + n] - math.sqrt(4 * np.pi) * sp.sph_harm_y(n, 0, theta, lam).real
                )
            ),
        )
        for m in range(1, n + 1):
            y = math.sqrt(8 * np.pi) * (-1.0) ** m * sp.sph_harm_y(n, m, theta, lam)
            worst = max(worst, np.max(np.abs(e[:, n * n + n + m] - y.real)))
            worst = max(worst, np.max(np.abs(e[:, n * n + n - m] - y.imag)))
    assert worst < 1e-12


def test_orthonormality_by_quadrature():
    # (1/4pi) int e_nm e_kl cos(phi) dphi dlam = delta on a full-sphere Gauss-Legendre grid
    n_max = 16
    x, w = np.polynomial.legendre.leggauss(24)  # exact to degree 47 >= 2 n_max
    n_lam = 40  # trapezoid rule exact for |m| + |l| < 40
    lam = 2 * np.pi * np.arange(n_lam) / n_lam
    e = np.asarray(real_harmonics(lam[None, :], np.arcsin(x)[:, None], n_max))
    e = e.reshape(-1, n_coefs(n_max))
    quad = np.repeat(w, n_lam) * (2 * np.pi / n_lam)
    gram = e.T @ (quad[:, None] * e) / (4 * np.pi)
    assert np.max(np.abs(gram - np.eye(n_coefs(n_max)))) < 1e-13


def test_parity_eq21(points):
    n_max = 12
    lam, phi = points
    n, m = degrees_orders(n_max)
    e_n = np.asarray(real_harmonics(lam, phi, n_max))
    e_s = np.asarray(real_harmonics(lam, -phi, n_max))
    sign = np.where(symmetric_mask(n_max), 1.0, -1.0)
    np.testing.assert_allclose(e_s, sign * e_n, atol=1e-14)
    assert np.all(sign == (-1.0) ** (n + m))


def test_shapes_broadcast_and_jit():
    lam = jnp.zeros((3, 1))
    phi = jnp.linspace(-1, 1, 4)
    e = real_harmonics(lam, phi, 5)
    assert e.shape == (3, 4, 36) and e.dtype == jnp.float64
    assert assoc_legendre(jnp.zeros((2, 3)), 4).shape == (2, 3, 5, 5)
    assert assoc_legendre(0.5, 0).shape == (1, 1)


def test_gradients_finite_at_the_poles():
    # e_11 = sqrt(3) cos(phi) cos(lam): d/dphi at the north pole is -sqrt(3) cos(lam)
    lam, n_max = 0.7, 6
    jac = jax.jit(jax.jacfwd(lambda p: real_harmonics(lam, p, n_max)))
    d = np.asarray(jac(jnp.array([np.pi / 2, -np.pi / 2, 0.3])))  # (3, n_coefs, 3)
    np.testing.assert_allclose(d[0, coef_index(1, 1), 0], -math.sqrt(3) * math.cos(lam), atol=1e-14)
    assert np.all(np.isfinite(d))
    h = 1e-6
    fd = (real_harmonics(lam, 0.3 + h, n_max) - real_harmonics(lam, 0.3 - h, n_max)) / (2 * h)
    np.testing.assert_allclose(d[2, :, 2], fd, atol=1e-8)


@pytest.mark.skipif(np.finfo(np.longdouble).eps > 1e-18, reason="no extended precision")
def test_real_harmonics_near_the_poles_in_extended_precision(points):
    n_max = 64
    lam, _ = points
    k = np.arange(lam.size)
    # from 0.5 rad down to 1e-12 rad from both poles, through the switch of the recursion
    dist = np.logspace(np.log10(0.5), -12, lam.size)
    phi = np.where(k % 2 == 0, 1.0, -1.0) * (np.pi / 2 - dist)
    e = np.asarray(real_harmonics(lam, phi, n_max))
    p = assoc_legendre_longdouble(phi, n_max)
    n, m = degrees_orders(n_max)
    am = np.abs(m)
    trig = np.where(m >= 0, np.cos(am * lam[:, None]), np.sin(am * lam[:, None]))
    expected = p[:, n, am] * trig
    assert np.max(np.abs(e - expected)) < 1e-12
    pt = np.asarray(assoc_legendre(T_TEST, n_max))
    assert (
        np.max(np.abs(pt - assoc_legendre_longdouble(np.arcsin(np.longdouble(T_TEST)), n_max)))
        < 1e-12
    )
