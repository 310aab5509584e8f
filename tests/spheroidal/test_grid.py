"""Hemisphere grid (eqs 20-22, 38) and patch maps (eqs 32-34)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.special as sp

import jaxmark  # noqa: F401  (float64)
from jaxmark.spheroidal import HemisphereGrid, hemisphere_grid, patch_to_sphere, sphere_to_patch


def test_grid_layout_and_defaults():
    g = hemisphere_grid()
    assert isinstance(g, HemisphereGrid)
    assert g.n_phi == 64 and g.n_lambda == 128
    assert g.t.shape == g.phi.shape == g.weights.shape == (64,) and g.lam.shape == (128,)
    assert all(a.dtype == jnp.float64 for a in g)
    t = np.asarray(g.t)
    assert np.all(np.diff(t) > 0) and 0 < t[0] and t[-1] < 1
    np.testing.assert_allclose(np.sin(np.asarray(g.phi)), t, atol=1e-15)
    np.testing.assert_allclose(g.lam, 2 * np.pi * np.arange(128) / 128, atol=0)


@pytest.mark.parametrize("n_phi", [1, 5, 32, 64, 100])
def test_nodes_are_the_positive_half_of_the_gauss_legendre_rule(n_phi):
    g = hemisphere_grid(n_phi, 8)
    x, w = np.polynomial.legendre.leggauss(2 * n_phi)
    np.testing.assert_allclose(g.t, x[x > 0], atol=1e-15)
    np.testing.assert_allclose(g.weights, 2 * w[x > 0], rtol=1e-11, atol=1e-13)
    assert abs(float(jnp.sum(g.weights)) - 2.0) < 1e-14


@pytest.mark.parametrize("n_phi", [4, 64])
def test_rule_integrates_even_polynomials_exactly(n_phi):
    # sum_j w_j P_2k(t_j) == int_{-1}^{1} P_2k(t) dt = 2 delta_k0 for 2k <= 4 n_phi - 1
    g = hemisphere_grid(n_phi, 8)
    t, w = np.asarray(g.t), np.asarray(g.weights)
    for k in range(0, 2 * n_phi):
        assert abs(np.sum(w * sp.eval_legendre(2 * k, t)) - 2.0 * (k == 0)) < 1e-14, k
    # and not beyond that degree (the rule has 2 n_phi nodes)
    assert abs(np.sum(w * sp.eval_legendre(4 * n_phi, t))) > 1e-3


def test_point_weights_and_mesh():
    g = hemisphere_grid(16, 33)
    pw = np.asarray(g.point_weights())
    assert pw.shape == (16, 33)
    assert abs(pw.sum() - 2 * np.pi) < 1e-13
    # int_north cos(phi)^2 dOmega = 2 pi int_0^1 (1 - t^2) dt = 4 pi / 3 (even in t: exact)
    lam, phi = g.mesh()
    assert lam.shape == phi.shape == (16, 33)
    assert abs(np.sum(pw * np.cos(np.asarray(phi)) ** 2) - 4 * np.pi / 3) < 1e-13
    np.testing.assert_array_equal(np.asarray(lam)[3], np.asarray(g.lam))
    np.testing.assert_array_equal(np.asarray(phi)[:, 5], np.asarray(g.phi))


def test_grid_is_a_pytree():
    g = hemisphere_grid(8, 16)
    leaves, treedef = jax.tree_util.tree_flatten(g)
    assert len(leaves) == 4
    g2 = jax.tree_util.tree_unflatten(treedef, leaves)
    assert isinstance(g2, HemisphereGrid)
    total = jax.jit(lambda grid: jnp.sum(grid.point_weights()))(g)
    assert abs(float(total) - 2 * np.pi) < 1e-13


def test_bad_sizes():
    with pytest.raises(ValueError):
        hemisphere_grid(0, 8)


def test_patch_maps():
    L_M = 2.5
    l = np.array([0.0, 0.5, 1.25, 2.5])
    xi = np.array([0.0, 1.0, -1.0, 7.0])
    phi, lam = patch_to_sphere(l, xi, L_M)
    np.testing.assert_allclose(phi, [np.pi / 2, 0.4 * np.pi, np.pi / 4, 0.0], atol=1e-15)
    np.testing.assert_allclose(lam, [0.0, 1.0, 2 * np.pi - 1.0, 7.0 - 2 * np.pi], atol=1e-15)
    l2, xi2 = sphere_to_patch(phi, lam, L_M)
    np.testing.assert_allclose(l2, l, atol=1e-15)
    np.testing.assert_allclose(xi2, np.mod(xi, 2 * np.pi), atol=1e-15)
    # the mirrored half maps like the north (eq. 31)
    l3, xi3 = sphere_to_patch(-phi, lam, L_M)
    np.testing.assert_allclose(l3, l, atol=1e-15)
    np.testing.assert_allclose(xi3, xi2, atol=0)


def test_patch_maps_ranges_and_gradient():
    lam = patch_to_sphere(0.3, -1e-300, 1.0)[1]
    assert 0.0 <= float(lam) < 2 * np.pi
    dphi = jax.grad(lambda l: patch_to_sphere(l, 0.0, 2.0)[0])(0.7)
    np.testing.assert_allclose(dphi, -np.pi / 4, rtol=1e-15)
