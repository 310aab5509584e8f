"""The differentiable attacks give the exact attacks' output for the same seed."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from jax.test_util import check_grads

from jaxmark.attacks import ATTACKS
from jaxmark.tune import attacks as ta


def test_noise_matches_exact_attack(blob):
    v, f = blob
    for percent, seed in ((0.3, 1), (0.9, 7)):
        exact, _ = ATTACKS["uniform_noise"](v, f, percent=percent, seed=seed)
        got = ta.uniform_noise(jnp.asarray(v), jnp.asarray(f), percent, ta.noise_draw(len(v), seed))
        np.testing.assert_allclose(np.asarray(got), exact, rtol=0, atol=1e-13)


def test_liris_noise_matches_exact_attack(blob):
    v, f = blob
    exact, _ = ATTACKS["liris_noise"](v, f, intensity=0.3, seed=4)
    got = ta.liris_noise(jnp.asarray(v), 0.3, ta.liris_noise_draw(len(v), 4))
    np.testing.assert_allclose(np.asarray(got), exact, rtol=0, atol=1e-13)


def test_jax_noise_draw_is_in_the_unit_ball():
    d = np.asarray(ta.noise_draw_jax(jax.random.key(0), 4000).offsets)
    r = np.linalg.norm(d, axis=1)
    assert r.max() <= 1.0
    # Uniform in the ball: P(r < 1/2) = 1/8.
    assert abs(np.mean(r < 0.5) - 0.125) < 0.02


@pytest.mark.parametrize("iterations", [1, 5])
def test_taubin_matches_exact_attack(blob, iterations):
    v, f = blob
    exact, _ = ATTACKS["taubin_smoothing"](v, f, iterations=iterations)
    op = ta.LinearSmoothing.taubin(f, len(v), iterations)
    np.testing.assert_allclose(np.asarray(op(jnp.asarray(v))), exact, rtol=0, atol=1e-12)


def test_laplacian_matches_exact_attack_with_boundary(blob):
    v, f = blob
    f_open = f[20:]  # open the surface: boundary vertices are frozen
    exact, _ = ATTACKS["laplacian_smoothing"](v, f_open, iterations=6, lambda_=0.1)
    op = ta.LinearSmoothing.laplacian(f_open, len(v), 6, lambda_=0.1)
    np.testing.assert_allclose(np.asarray(op(jnp.asarray(v))), exact, rtol=0, atol=1e-12)


def test_similarity_matches_exact_attack(blob):
    v, f = blob
    exact, _ = ATTACKS["random_similarity"](v, f, seed=11)
    got = ta.similarity(jnp.asarray(v), jnp.asarray(f), ta.similarity_draw(11))
    np.testing.assert_allclose(np.asarray(got), exact, rtol=0, atol=1e-12)


def test_quantization_value_exact_gradient_identity(blob):
    v, f = blob
    exact, _ = ATTACKS["quantization"](v, f, bits=8)
    x = jnp.asarray(v)
    np.testing.assert_allclose(np.asarray(ta.quantization(x, 8)), exact, rtol=0, atol=1e-15)
    w = jnp.asarray(np.random.default_rng(0).normal(size=v.shape))
    g = jax.grad(lambda x: jnp.sum(w * ta.quantization(x, 8)))(x)
    np.testing.assert_allclose(np.asarray(g), np.asarray(w))


def test_smoothing_gradients_forward_and_reverse(blob):
    v, f = blob
    op = ta.LinearSmoothing.taubin(f, len(v), 2)
    draw = ta.noise_draw(len(v), 0)
    check_grads(jax.jit(lambda x: op(x)[:50]), (jnp.asarray(v),), order=1, modes=("fwd", "rev"))
    check_grads(
        jax.jit(lambda x: ta.uniform_noise(x, jnp.asarray(f), 0.5, draw)),
        (jnp.asarray(v),), order=1, modes=("fwd", "rev"),
    )  # fmt: skip


def test_paper_attack_names(blob):
    v, f = blob
    a = ta.paper_attack("E_taubin_2", f, len(v), similarity=False)
    exact, _ = ATTACKS["taubin_smoothing"](v, f, iterations=2)
    np.testing.assert_allclose(np.asarray(a(jnp.asarray(v), jax.random.key(0))), exact, atol=1e-12)
    assert ta.paper_attack("B_noise_0.3", f, len(v)).random
    with pytest.raises(KeyError, match="simplification"):
        ta.paper_attack("H_simplification_0.2", f, len(v))
