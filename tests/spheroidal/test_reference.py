"""The fast JAX code held against the slow numpy/scipy reference to 1e-12."""

import numpy as np
import pytest

import jaxmark  # noqa: F401  (float64)
from jaxmark.spheroidal import (
    assoc_legendre,
    forward_grid,
    forward_points,
    inverse_grid,
    n_coefs,
    real_harmonics,
    symmetric_mask,
    synthesize_points,
)
from jaxmark.spheroidal.reference import (
    assoc_legendre_ref,
    forward_grid_ref,
    forward_points_ref,
    inverse_grid_ref,
    real_harmonics_ref,
    synthesize_points_ref,
)


def test_reference_routes_agree():
    # sph_harm_y and assoc_legendre_p_all, two independent scipy routes, give the same e_nm
    n_max = 20
    rng = np.random.default_rng(0)
    lam = rng.uniform(0, 2 * np.pi, 80)
    phi = rng.uniform(-np.pi / 2, np.pi / 2, 80)
    e = real_harmonics_ref(lam, phi, n_max)
    p = assoc_legendre_ref(np.sin(phi), n_max)
    worst = 0.0
    for n in range(n_max + 1):
        for m in range(-n, n + 1):
            trig = np.cos(m * lam) if m >= 0 else np.sin(-m * lam)
            worst = max(worst, np.max(np.abs(e[:, n * n + n + m] - p[:, n, abs(m)] * trig)))
    assert worst < 1e-12


def test_reference_poles_closed_form():
    p = assoc_legendre_ref(np.array([1.0, -1.0, 0.5]), 5)
    np.testing.assert_allclose(p[0, :, 0], np.sqrt(2 * np.arange(6) + 1))
    np.testing.assert_allclose(p[1, :, 0], (-1.0) ** np.arange(6) * np.sqrt(2 * np.arange(6) + 1))
    assert np.all(p[:2, :, 1:] == 0)


@pytest.mark.parametrize("n_max", [12, 64])
def test_harmonics_fast_vs_reference(n_max, points):
    lam, phi = points
    e = np.asarray(real_harmonics(lam, phi, n_max))
    ref = real_harmonics_ref(lam, phi, n_max)
    # where scipy itself is accurate (see the reference module): all points at n_max = 12,
    # |phi| < 1.3 and the poles exactly at n_max = 64
    keep = (np.abs(phi) < 1.3) | (np.abs(phi) == np.pi / 2) | (n_max <= 32)
    assert np.max(np.abs(e[keep] - ref[keep])) < 1e-12
    rng = np.random.default_rng(n_max + 1)
    t = np.concatenate([rng.uniform(-0.95, 0.95, len(lam) - 3), [1.0, -1.0, 0.0]])
    assert (
        np.max(np.abs(np.asarray(assoc_legendre(t, n_max)) - assoc_legendre_ref(t, n_max))) < 1e-12
    )


@pytest.mark.parametrize("method", ["dft", "fft"])
def test_grid_transforms_fast_vs_reference(method, plan12, plan12_fft):
    plan = plan12 if method == "dft" else plan12_fft
    rng = np.random.default_rng(2)
    v = rng.normal(size=(64, 128))
    c_ref = forward_grid_ref(plan.grid, v, 12)
    c = np.asarray(forward_grid(plan, v))
    assert np.max(np.abs(c - c_ref)) < 1e-12
    assert np.max(np.abs(c_ref[~symmetric_mask(12)])) < 1e-14  # the mirror folding of eq. 22
    coeffs = rng.normal(size=169)
    assert (
        np.max(
            np.abs(np.asarray(inverse_grid(plan, coeffs)) - inverse_grid_ref(plan.grid, coeffs, 12))
        )
        < 1e-12
    )


def test_grid_transforms_fast_vs_reference_coarse_grid(plan12_coarse):
    # 5 rings: the quadrature is not exact for n_max = 12, the sums must still agree
    rng = np.random.default_rng(3)
    v = rng.normal(size=(5, 128))
    c = forward_grid(plan12_coarse, v)
    np.testing.assert_allclose(c, forward_grid_ref(plan12_coarse.grid, v, 12), atol=1e-12)
    coeffs = rng.normal(size=169) / 13
    np.testing.assert_allclose(
        inverse_grid(plan12_coarse, coeffs),
        inverse_grid_ref(plan12_coarse.grid, coeffs, 12),
        atol=1e-12,
    )


@pytest.mark.parametrize("n_max", [6, 64])
def test_point_transforms_fast_vs_reference(n_max, north_points):
    lam, phi, w, v = north_points
    np.testing.assert_allclose(
        forward_points(lam, phi, w, v, n_max), forward_points_ref(lam, phi, w, v, n_max), atol=1e-12
    )
    rng = np.random.default_rng(n_max)
    coeffs = rng.normal(size=n_coefs(n_max)) / np.sqrt(n_coefs(n_max))
    np.testing.assert_allclose(
        synthesize_points(coeffs, lam, phi, n_max),
        synthesize_points_ref(coeffs, lam, phi, n_max),
        atol=1e-12,
    )
