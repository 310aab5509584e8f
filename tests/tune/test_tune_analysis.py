"""The differentiable analysis reproduces the real one and its gradients are right."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from jax.test_util import check_grads

from jaxmark import Params
from jaxmark.mesh.frame import normalization_frame
from jaxmark.scheme.embedder import ratios, strengths, watermarks
from jaxmark.tune.analysis import DiffAnalysis, JaxSmoother, detection_value, jax_frame

PARAMS = Params(n_patches=3, n_high=8)  # the same as conftest.py's


@pytest.fixture(scope="module")
def diff(analysed):
    an, a, _ = analysed
    return DiffAnalysis.build(an, a)


def test_smoother_and_frame_match_numpy(blob, analysed):
    v, _ = blob
    an, a, _ = analysed
    js = JaxSmoother.from_smoother(an.smoother)
    lifted = an.fill.lift @ v
    np.testing.assert_allclose(np.asarray(js(jnp.asarray(lifted))), an.smoother(lifted), atol=1e-12)
    smooth = an.smoother(lifted)
    ref = normalization_frame(smooth, an.fill.faces)
    got = jax_frame(jnp.asarray(smooth), jnp.asarray(an.fill.faces))
    np.testing.assert_allclose(np.asarray(got.centroid), ref.centroid, atol=1e-13)
    np.testing.assert_allclose(np.asarray(got.rotation), ref.rotation, atol=1e-11)
    assert float(got.scale) == pytest.approx(ref.scale, rel=1e-13)


def test_coefficients_match_the_analysis(blob, analysed, diff, random_rotation):
    v, _ = blob
    an, a, _ = analysed
    coeffs = jax.jit(lambda d, x: d.coeffs(x))
    np.testing.assert_allclose(np.asarray(coeffs(diff, jnp.asarray(v))), a.coeffs, atol=1e-14)
    frozen = DiffAnalysis.build(an, a, frame="frozen")
    np.testing.assert_allclose(np.asarray(coeffs(frozen, jnp.asarray(v))), a.coeffs, atol=1e-14)
    # A similarity transform moves the frame with the mesh: the coefficients stay.
    moved = 1.7 * v @ random_rotation(3).T + np.array([0.3, -2.0, 1.0])
    np.testing.assert_allclose(np.asarray(coeffs(diff, jnp.asarray(moved))), a.coeffs, atol=1e-12)


def test_gradients_against_finite_differences(blob, diff):
    v, _ = blob
    x = jnp.asarray(v)
    probe = jnp.asarray(np.random.default_rng(1).normal(size=(diff.n_patches, diff.n_coef)))

    def f(x):
        return jnp.sum(probe * diff.coeffs(x))

    fj = jax.jit(f)
    check_grads(fj, (x,), order=1, modes=("fwd", "rev"), atol=1e-6, rtol=1e-5)
    g = np.asarray(jax.jit(jax.grad(f))(x))
    h = 1e-6
    # Central differences on the coordinates with the largest gradients.
    for idx in np.argsort(-np.abs(g).ravel())[:4]:
        i, k = divmod(int(idx), 3)
        e = np.zeros_like(v)
        e[i, k] = h
        fd = (float(fj(x + e)) - float(fj(x - e))) / (2 * h)
        assert fd == pytest.approx(g[i, k], rel=1e-5, abs=1e-9)


def test_detection_value_matches_detector_and_differentiates(analysed):
    _, a, streams = analysed
    w = watermarks(streams, PARAMS)[a.patch_ids]
    c = strengths(PARAMS)
    u = jnp.asarray(a.coeffs)
    rng = np.random.default_rng(2)
    u_att = u * (1 + 0.004 * rng.normal(size=u.shape))
    dv = detection_value(u_att, w, c, PARAMS.t_min, PARAMS.n_low, PARAMS.n_high, PARAMS.pfa)
    ref = ratios(np.asarray(u_att), w, PARAMS)
    assert float(dv.d_low) == pytest.approx(float(ref.d_low), abs=1e-13)
    assert float(dv.sigma) == pytest.approx(float(ref.sigma_low), rel=1e-12)

    p = PARAMS

    def f(u):  # the threshold is held fixed in the gradient: check the part that moves
        return detection_value(u, w, c, p.t_min, p.n_low, p.n_high, p.pfa).d_low

    g = np.asarray(jax.grad(f)(u_att))
    h = 1e-9
    for idx in np.argsort(-np.abs(g).ravel())[:5]:
        e = np.zeros(u.shape)
        e.flat[idx] = h
        fd = (float(f(u_att + e)) - float(f(u_att - e))) / (2 * h)
        assert fd == pytest.approx(g.flat[idx], rel=1e-4)
