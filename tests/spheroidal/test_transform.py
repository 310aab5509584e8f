"""Forward / inverse transforms (eqs 13, 18-22, 51): round trips, consistency, gradients."""

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from jax.test_util import check_grads

import jaxmark  # noqa: F401  (float64)
from jaxmark.spheroidal import (
    TransformPlan,
    basis_points,
    coef_index,
    forward_grid,
    forward_grid_batch,
    forward_points,
    inverse_grid,
    inverse_grid_batch,
    make_plan,
    n_coefs,
    symmetric_mask,
    synthesize_difference,
    synthesize_points,
)


def _symmetric_coeffs(rng, n_max, batch=()):
    """Random symmetric coefficients of a unit-RMS function (sum of squares 1)."""
    c = rng.normal(size=batch + (n_coefs(n_max),)) * symmetric_mask(n_max)
    return c / np.linalg.norm(c, axis=-1, keepdims=True)


@pytest.mark.parametrize("method", ["dft", "fft"])
def test_roundtrip_n12(method, plan12, plan12_fft):
    plan = plan12 if method == "dft" else plan12_fft
    assert plan.lam_transform == method
    rng = np.random.default_rng(0)
    for _ in range(3):
        c = rng.normal(size=n_coefs(12)) * symmetric_mask(12)  # O(1) coefficients
        c2 = forward_grid(plan, inverse_grid(plan, c))
        assert np.max(np.abs(np.asarray(c2) - c)) < 1e-12


def test_roundtrip_n64(plan64):
    rng = np.random.default_rng(1)
    for _ in range(2):
        c = _symmetric_coeffs(rng, 64) * 10.0
        c2 = forward_grid(plan64, inverse_grid(plan64, c))
        assert np.max(np.abs(np.asarray(c2) - c)) < 1e-12


def test_roundtrip_fails_on_a_grid_too_small(plan12_coarse):
    # the round trip is a real check: with too few rings it is off by far more than 1e-12
    c = _symmetric_coeffs(np.random.default_rng(2), 12)
    c2 = forward_grid(plan12_coarse, inverse_grid(plan12_coarse, c))
    assert np.max(np.abs(np.asarray(c2) - c)) > 1e-6


def test_odd_coefficients_are_exactly_zero(plan12):
    v = np.random.default_rng(3).normal(size=(64, 128))
    c = np.asarray(forward_grid(plan12, v))
    assert np.all(c[~symmetric_mask(12)] == 0.0)
    assert np.all(c[symmetric_mask(12)] != 0.0)


def test_known_functions(plan12):
    lam, phi = plan12.grid.mesh()
    # U = 1 -> u_00 = 1
    c = np.asarray(forward_grid(plan12, jnp.ones((64, 128))))
    expected = np.zeros(169)
    expected[0] = 1.0
    np.testing.assert_allclose(c, expected, atol=1e-14)
    # U = sin^2 phi = 1/3 + 2/(3 sqrt 5) P*_20  (normalization of eq. 18, the 1/2pi of eq. 22)
    c = np.asarray(forward_grid(plan12, jnp.sin(phi) ** 2))
    expected = np.zeros(169)
    expected[coef_index(0, 0)] = 1 / 3
    expected[coef_index(2, 0)] = 2 / (3 * math.sqrt(5))
    np.testing.assert_allclose(c, expected, atol=1e-14)
    # U = cos(phi)^2 sin(2 lam) = (2 / sqrt 15) e_{2,-2}
    c = np.asarray(forward_grid(plan12, jnp.cos(phi) ** 2 * jnp.sin(2 * lam)))
    expected = np.zeros(169)
    expected[coef_index(2, -2)] = 2 / math.sqrt(15)
    np.testing.assert_allclose(c, expected, atol=1e-14)


def test_dft_and_fft_agree(plan12, plan12_fft):
    rng = np.random.default_rng(4)
    v = rng.normal(size=(5, 64, 128))
    np.testing.assert_allclose(
        forward_grid_batch(plan12, v), forward_grid_batch(plan12_fft, v), atol=1e-14
    )
    c = rng.normal(size=(5, 169))
    np.testing.assert_allclose(
        inverse_grid_batch(plan12, c), inverse_grid_batch(plan12_fft, c), atol=1e-13
    )


def test_inverse_grid_equals_synthesis_at_the_nodes(plan12):
    # all coefficients are used, the n + m odd ones too
    c = np.random.default_rng(5).normal(size=169) / 13.0
    lam, phi = plan12.grid.mesh()
    np.testing.assert_allclose(
        inverse_grid(plan12, c), synthesize_points(c, lam, phi, 12), atol=1e-13
    )


def test_forward_points_on_the_grid_equals_forward_grid(plan12):
    v = np.random.default_rng(6).normal(size=(64, 128))
    lam, phi = plan12.grid.mesh()
    w = plan12.grid.point_weights()
    cp = forward_points(lam.ravel(), phi.ravel(), w.ravel(), v.ravel(), 12)
    np.testing.assert_allclose(cp, forward_grid(plan12, v), atol=1e-13)
    assert np.all(np.asarray(cp)[~symmetric_mask(12)] == 0.0)


def test_forward_points_scattered_quadrature():
    # random points, Monte-Carlo-free: a fine midpoint rule in (t, lam) on the hemisphere;
    # U = band-limited symmetric function, so the result converges to its coefficients
    n_max = 6
    rng = np.random.default_rng(7)
    c = _symmetric_coeffs(rng, n_max)
    nt, nl = 400, 64
    t = (np.arange(nt) + 0.5) / nt
    lam = 2 * np.pi * np.arange(nl) / nl
    phi = np.arcsin(t)
    lam2, phi2 = np.meshgrid(lam, phi)
    w = np.full(lam2.shape, (1.0 / nt) * (2 * np.pi / nl))
    assert abs(w.sum() - 2 * np.pi) < 1e-12
    v = synthesize_points(c, lam2, phi2, n_max)
    cp = np.asarray(forward_points(lam2.ravel(), phi2.ravel(), w.ravel(), v.ravel(), n_max))
    assert np.max(np.abs(cp - c)) < 1e-4  # midpoint rule, error O(1/nt^2)
    # mirrored points give the same symmetric coefficients
    cm = forward_points(lam2.ravel(), -phi2.ravel(), w.ravel(), v.ravel(), n_max)
    np.testing.assert_allclose(cm, cp, atol=1e-15)


def test_basis_points_linear_map(north_points):
    n_max = 6
    lam, phi, w, v = north_points
    b = np.asarray(basis_points(lam, phi, n_max))
    assert b.shape == (lam.size, n_coefs(n_max))
    assert np.all(b[:, ~symmetric_mask(n_max)] == 0.0)
    np.testing.assert_allclose(b.T @ (w * v), forward_points(lam, phi, w, v, n_max), atol=1e-14)
    c = _symmetric_coeffs(np.random.default_rng(8), n_max)
    np.testing.assert_allclose(2 * np.pi * b @ c, synthesize_points(c, lam, phi, n_max), atol=1e-13)


def test_synthesize_difference():
    n_max = 6
    rng = np.random.default_rng(9)
    old = rng.normal(size=49)
    new = old + rng.normal(size=49) * 0.1
    lam = rng.uniform(0, 2 * np.pi, (4, 30))
    phi = rng.uniform(0, np.pi / 2, (4, 30))
    d = synthesize_difference(new, old, lam, phi, n_max)
    assert d.shape == (4, 30)
    np.testing.assert_allclose(
        d,
        synthesize_points(new, lam, phi, n_max) - synthesize_points(old, lam, phi, n_max),
        atol=1e-13,
    )
    mask = np.zeros(49, bool)
    mask[1:] = True  # L_0 of eq. 39: everything but the DC term
    mask &= symmetric_mask(n_max)
    dm = synthesize_difference(new, old, lam, phi, n_max, mask=mask)
    np.testing.assert_allclose(
        dm, synthesize_points(np.where(mask, new - old, 0.0), lam, phi, n_max), atol=1e-14
    )
    assert not np.allclose(dm, d)
    zero = synthesize_difference(new, old, lam, phi, n_max, mask=np.zeros(49, bool))
    assert np.all(np.asarray(zero) == 0.0)


def test_batches_equal_loops(plan12):
    rng = np.random.default_rng(10)
    v = rng.normal(size=(5, 64, 128))
    cb = np.asarray(forward_grid_batch(plan12, v))
    cl = np.stack([np.asarray(forward_grid(plan12, x)) for x in v])
    np.testing.assert_allclose(cb, cl, atol=1e-15)
    np.testing.assert_allclose(cb, jax.vmap(forward_grid, in_axes=(None, 0))(plan12, v), atol=1e-15)
    c = rng.normal(size=(5, 169))
    vb = np.asarray(inverse_grid_batch(plan12, c))
    vl = np.stack([np.asarray(inverse_grid(plan12, x)) for x in c])
    np.testing.assert_allclose(vb, vl, atol=1e-14)
    with pytest.raises(ValueError):
        forward_grid_batch(plan12, v[0])
    with pytest.raises(ValueError):
        forward_grid(plan12, v[:, :32])


def test_plan_is_a_pytree_with_static_n_max(plan12):
    leaves, treedef = jax.tree_util.tree_flatten(plan12)
    assert len(leaves) == 7  # 4 grid arrays + 3 tables
    again = jax.tree_util.tree_unflatten(treedef, leaves)
    assert isinstance(again, TransformPlan) and again.n_max == 12
    assert plan12.n_coefs == 169

    @jax.jit
    def f(p, v):
        assert isinstance(p.n_max, int)  # static under jit
        return forward_grid(p, v)[: p.n_coefs]

    v = np.ones((64, 128))
    np.testing.assert_allclose(f(plan12, v)[0], 1.0, atol=1e-14)
    assert plan12.analysis.shape == (13, 64, 7)
    with pytest.raises(ValueError):
        make_plan(12, 64, 24)
    with pytest.raises(ValueError):
        make_plan(12, lam_transform="slow")


def test_bad_coefficient_length(plan12):
    with pytest.raises(ValueError):
        inverse_grid(plan12, np.zeros(168))
    with pytest.raises(ValueError):
        synthesize_points(np.zeros(10), 0.0, 0.0, 2)


def test_check_grads_grid_transforms():
    plan = make_plan(4, 6, 12)
    rng = np.random.default_rng(11)
    v = jnp.asarray(rng.normal(size=(6, 12)))
    check_grads(jax.jit(lambda x: forward_grid(plan, x)), (v,), order=1, modes=("fwd", "rev"))
    c = jnp.asarray(rng.normal(size=25))
    check_grads(jax.jit(lambda x: inverse_grid(plan, x)), (c,), order=1, modes=("fwd", "rev"))

    # through the tables too (e.g. a plan built from traced quantities): reverse mode
    def total(a):
        return jnp.sum(forward_grid(dataclasses.replace(plan, analysis=a), v) ** 2)

    g = jax.grad(total)(plan.analysis)
    h = 1e-6
    e = np.zeros(plan.analysis.shape)
    e[1, 2, 0] = h
    fd = (total(plan.analysis + e) - total(plan.analysis - e)) / (2 * h)
    np.testing.assert_allclose(g[1, 2, 0], fd, rtol=1e-6)


def test_check_grads_point_transforms():
    n_max = 6
    rng = np.random.default_rng(12)
    lam = jnp.asarray(rng.uniform(0, 2 * np.pi, 15))
    phi = jnp.asarray(rng.uniform(0.05, 1.5, 15))
    w = jnp.asarray(rng.uniform(0.1, 0.5, 15))
    v = jnp.asarray(rng.normal(size=15))
    check_grads(
        jax.jit(lambda a, b, c, d: forward_points(a, b, c, d, n_max)),
        (lam, phi, w, v),
        order=1,
        modes=("fwd", "rev"),
    )
    coeffs = jnp.asarray(rng.normal(size=49))
    check_grads(
        jax.jit(lambda c, a, b: synthesize_points(c, a, b, n_max)),
        (coeffs, lam, phi),
        order=1,
        modes=("fwd", "rev"),
    )
