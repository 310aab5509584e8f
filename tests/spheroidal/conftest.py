"""Shared plans and sample points of the spheroidal tests.

The tests reuse a few array shapes and degrees on purpose: XLA compiles each jitted function
once per (shapes, static arguments), and compilation dominates the run time of this suite.
"""

import numpy as np
import pytest

import jaxmark  # noqa: F401  (float64)
from jaxmark.spheroidal import make_plan

N_POINTS = 120  # scattered sample points of the harmonics / point-transform tests


@pytest.fixture(scope="session")
def plan12():
    return make_plan(12, 64, 128)


@pytest.fixture(scope="session")
def plan12_fft():
    return make_plan(12, 64, 128, lam_transform="fft")


@pytest.fixture(scope="session")
def plan64():
    # the smallest grid on which the n_max = 64 round trip is exact: 4 n_phi - 1 >= 128 and
    # n_lambda >= 129
    return make_plan(64, 40, 130)


@pytest.fixture(scope="session")
def plan12_coarse():
    # too few rings for an exact n_max = 12 round trip (4 * 5 - 1 = 19 < 24): quadrature only
    return make_plan(12, 5, 128)


@pytest.fixture(scope="session")
def points():
    """``(lam, phi)`` of N_POINTS points over the sphere, poles and equator included."""
    rng = np.random.default_rng(20261214)
    lam = rng.uniform(0, 2 * np.pi, N_POINTS)
    phi = rng.uniform(-np.pi / 2, np.pi / 2, N_POINTS)
    phi[:5] = [np.pi / 2, -np.pi / 2, 0.0, np.pi / 2 - 1e-7, -np.pi / 2 + 1e-9]
    return lam, phi


@pytest.fixture(scope="session")
def north_points(points):
    """``(lam, |phi|, weights, values)``: N_POINTS weighted samples of the northern half."""
    lam, phi = points
    rng = np.random.default_rng(7)
    w = rng.uniform(0, 2 * 2 * np.pi / N_POINTS, N_POINTS)
    v = rng.normal(size=N_POINTS)
    return lam, np.abs(phi), w, v
