"""Noise: bounded by its amplitude, not zero, boundary kept where the benchmark keeps it."""

import numpy as np
import pytest

from jaxmark.attacks._mesh import boundary_vertex_mask, surface_centroid
from jaxmark.attacks.noise import liris_noise, uniform_noise


@pytest.mark.parametrize("percent", [0.3, 0.7, 0.9])
def test_uniform_noise_in_ball(percent, bumpy_sphere):
    v, f = bumpy_sphere
    w, g = uniform_noise(v, f, percent=percent, seed=3)
    np.testing.assert_array_equal(g, f)
    radius = percent / 100 * np.linalg.norm(v - surface_centroid(v, f), axis=1).max()
    d = np.linalg.norm(w - v, axis=1)
    assert d.max() <= radius * (1 + 1e-12)
    assert d.min() > 0
    assert d.max() > 0.95 * radius
    # Uniform in the ball: P(|d| < R / 2) = 1/8, mean displacement ~ 0.
    assert abs(np.mean(d < radius / 2) - 1 / 8) < 0.03
    assert np.linalg.norm((w - v).mean(axis=0)) < 0.1 * radius


def test_uniform_noise_zero_is_identity(small_sphere):
    v, f = small_sphere
    w, _ = uniform_noise(v, f, percent=0.0, seed=1)
    np.testing.assert_array_equal(w, v)
    with pytest.raises(ValueError):
        uniform_noise(v, f, percent=-1.0, seed=1)


@pytest.mark.parametrize("intensity", [0.05, 0.1, 0.3, 0.5])
def test_liris_noise_bounded_boundary_kept(intensity, open_cap):
    v, f = open_cap
    w, g = liris_noise(v, f, intensity=intensity, seed=4)
    np.testing.assert_array_equal(g, f)
    amplitude = intensity / 100 * np.linalg.norm(v - v.mean(axis=0), axis=1).mean()
    d = w - v
    assert np.abs(d).max() <= amplitude * (1 + 1e-12)
    boundary = boundary_vertex_mask(f, len(v))
    assert boundary.any()
    np.testing.assert_array_equal(w[boundary], v[boundary])
    assert (np.abs(d[~boundary]) > 0).all()
    # Uniform on [-A, A] per coordinate: E|d| = A / 2.
    assert abs(np.abs(d[~boundary]).mean() / amplitude - 0.5) < 0.03


def test_liris_noise_can_move_boundary(open_cap):
    v, f = open_cap
    w, _ = liris_noise(v, f, intensity=0.3, keep_boundary=False, seed=4)
    assert (np.abs(w - v) > 0).all()
