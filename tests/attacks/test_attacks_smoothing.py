"""Smoothing lowers a measured roughness, keeps connectivity, and follows its formula."""

import numpy as np
import pytest

from jaxmark.attacks._mesh import boundary_vertex_mask, umbrella_matrix
from jaxmark.attacks.smoothing import laplacian_smoothing, taubin_mu, taubin_smoothing


def roughness(v, f):
    """Mean norm of the umbrella Laplacian, relative to the mean edge length."""
    w, _ = umbrella_matrix(f, len(v))
    e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    return (
        np.linalg.norm(w @ v - v, axis=1).mean()
        / np.linalg.norm(v[e[:, 0]] - v[e[:, 1]], axis=1).mean()
    )


def test_taubin_mu():
    assert taubin_mu(0.6, 0.1) == pytest.approx(1 / (0.1 - 1 / 0.6))
    assert taubin_mu() == pytest.approx(-0.638297872, abs=1e-9)


def test_taubin_reduces_roughness(bumpy_sphere, helpers):
    v, f = bumpy_sphere
    r0 = roughness(v, f)
    values = [r0]
    for it in (2, 5, 12):
        w, g = taubin_smoothing(v, f, iterations=it)
        np.testing.assert_array_equal(g, f)
        values.append(roughness(w, g))
    assert all(b < a for a, b in zip(values, values[1:], strict=False))
    assert values[-1] < 0.6 * r0
    # Taubin's lambda|mu pair barely shrinks: volume kept within 2% after 12 iterations,
    # where plain Laplacian smoothing with the same lambda loses more.
    w, _ = taubin_smoothing(v, f, iterations=12)
    vol0 = helpers.signed_volume(v, f)
    taubin_loss = 1 - helpers.signed_volume(w, f) / vol0
    assert abs(taubin_loss) < 0.02
    lap, _ = laplacian_smoothing(v, f, iterations=12, lambda_=0.6)
    assert 1 - helpers.signed_volume(lap, f) / vol0 > 2 * abs(taubin_loss)


def test_taubin_zero_iterations_is_identity(small_sphere):
    v, f = small_sphere
    w, _ = taubin_smoothing(v, f, iterations=0)
    np.testing.assert_array_equal(w, v)


@pytest.mark.parametrize("iterations", [5, 10, 30, 50])
def test_laplacian_reduces_roughness_keeps_boundary(iterations, open_cap):
    v, f = open_cap
    w, g = laplacian_smoothing(v, f, iterations=iterations, lambda_=0.1)
    np.testing.assert_array_equal(g, f)
    assert roughness(w, g) < roughness(v, f)
    boundary = boundary_vertex_mask(f, len(v))
    np.testing.assert_array_equal(w[boundary], v[boundary])
    assert (np.linalg.norm(w[~boundary] - v[~boundary], axis=1) > 0).all()


def test_laplacian_roughness_monotone(bumpy_sphere):
    v, f = bumpy_sphere
    values = [roughness(*laplacian_smoothing(v, f, iterations=k)) for k in (0, 5, 10, 30, 50)]
    assert all(b < a for a, b in zip(values, values[1:], strict=False))


def test_laplacian_step_formula():
    # Tetrahedron: each vertex's neighbours are the other three.
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
    f = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    w, _ = laplacian_smoothing(v, f, iterations=1, lambda_=0.1)
    expected = v + 0.1 * ((v.sum(axis=0) - v) / 3 - v)
    np.testing.assert_allclose(w, expected, atol=1e-15)
    t, _ = taubin_smoothing(v, f, iterations=1)
    mu = taubin_mu()
    step = v + 0.6 * ((v.sum(axis=0) - v) / 3 - v)
    np.testing.assert_allclose(t, step + mu * ((step.sum(axis=0) - step) / 3 - step), atol=1e-15)
