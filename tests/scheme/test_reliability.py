"""The weighted detector (jaxmark.scheme.reliability): its kernel against the numpy
reference, its stated Pfa against a Monte-Carlo H0, and the default path unchanged."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxmark import Mesh, Params, detect, embed
from jaxmark.mesh.procedural import bumpy_blob
from jaxmark.scheme import reliability as R
from jaxmark.scheme.analysis import Analyzer
from jaxmark.scheme.keys import key_streams
from jaxmark.scheme.tail import h0_v_moments, threshold_for_pfa_saddlepoint
from jaxmark.scheme.watermark import analyzer_for, detection_from_coeffs

PARAMS = Params(n_patches=3, n_high=8)
WEIGHTED = PARAMS.replace(detector="weighted")
KEY = "reliability key"


@pytest.mark.parametrize("c", [0.01, 0.05])
def test_vote_gain_matches_the_reference(c):
    rhos = [0.0, 0.02, 0.1, 0.3, 0.5, 0.7, 1.0, 1.3]
    got = np.asarray(R.vote_gain(jnp.asarray(rhos), c))
    ref = np.array([R.vote_gain_reference(r, c) for r in rhos])
    np.testing.assert_allclose(got, ref, rtol=0, atol=2e-6)
    # limits: no noise is the full margin over the H0 mean; the gain falls with rho
    assert got[0] == pytest.approx(1.0 - float(h0_v_moments(c)[0]), abs=1e-15)
    assert np.all(np.diff(got) < 0)
    assert float(R.vote_gain(R.RHO_MAX, c)) == 0.0


@pytest.mark.parametrize("c", [0.01, 0.05])
def test_vote_tilt_matches_the_reference(c):
    rhos = [0.01, 0.1, 0.3, 0.7, 1.0]
    got = np.asarray(R.vote_tilt(jnp.asarray(rhos), c))
    ref = np.array([R.vote_tilt_reference(r, c) for r in rhos])
    np.testing.assert_allclose(got, ref, rtol=1e-3)
    # the deflection weight near the H0 mean, ~ 1 / E1[1 - v] for a reliable vote
    var0 = float(h0_v_moments(c)[1])
    assert got[-1] == pytest.approx(float(R.vote_gain(1.0, c)) / var0, rel=2e-3)
    assert float(R.vote_tilt(R.RHO_MAX, c)) == 0.0 and float(R.vote_tilt(0.0, c)) == 1e8


def test_weights_are_the_linear_optimal_ones():
    coeffs = np.array([[0.0, 0.02, -0.05, 0.1]])
    norms = np.array([[1.0, 0.1, 0.1, 0.0]])
    om = np.asarray(R.reliability_weights(coeffs, norms, 1e-3, 0.01, weighting="deflection"))
    rho = 1e-3 * norms[0, 1:] / (0.01 * np.abs(coeffs[0, 1:]))
    want = np.asarray(R.vote_gain(rho, 0.01)) / float(h0_v_moments(0.01)[1])
    assert om[0, 0] == 0.0  # |u'| = 0: no vote
    np.testing.assert_allclose(om[0, 1:], want, rtol=1e-14)
    tilt = np.asarray(R.reliability_weights(coeffs, norms, 1e-3, 0.01))
    np.testing.assert_allclose(tilt[0, 1:], np.asarray(R.vote_tilt(rho, 0.01)), rtol=1e-14)
    assert tilt[0, 0] == 0.0


def test_noise_scale_recovers_iid_noise_on_a_smooth_field():
    v, f = bumpy_blob(4)
    u = np.linalg.norm(v, axis=1)
    rng = np.random.default_rng(0)
    base = R.noise_scale(u, f)  # the blob's own vertex-scale detail, read as noise
    assert base < 1e-3
    for s in (3e-3, 1e-2):
        est = R.noise_scale(u + s * rng.standard_normal(len(u)), f)
        assert 0.95 * s < est < 1.1 * s


def test_weighted_pfa_matches_monte_carlo_h0():
    """Random watermarks against fixed coefficients: the rate at which D_W passes the
    saddlepoint threshold for 1e-2 and 1e-3, with reliability-like weights."""
    rng = np.random.default_rng(1)
    k, n_max, n_low = 4, 5, 5
    n_coef = (n_max + 1) ** 2
    coeffs = np.exp(rng.uniform(np.log(2e-3), np.log(0.2), (k, n_coef)))
    coeffs *= rng.choice([-1.0, 1.0], coeffs.shape)
    norms = np.exp(rng.uniform(np.log(0.5), np.log(3.0), (k, n_coef)))
    c, t_min = 0.01, 1e-3
    omega = R.reliability_weights(coeffs, norms, 5e-5, c)
    mask = np.asarray(omega) > 0
    # the S_F of every sequence is the same here: |u'| (1 - c) >= t_min everywhere
    assert np.all(np.abs(coeffs) * (1 - c) >= t_min)
    _, sel = R.weighted_ratio(coeffs, np.zeros_like(coeffs), c, t_min, omega, n_low, n_max)
    sel = np.asarray(sel)
    assert 20 < sel.sum() <= mask.sum()
    thr = np.asarray(threshold_for_pfa_saddlepoint(jnp.array([1e-2, 1e-3]), omega, sel, c))

    @jax.jit
    def d_of(key):
        w = jax.random.uniform(key, (k, n_coef), jnp.float64, -1.0, 1.0)
        return R.weighted_ratio(coeffs, w, c, t_min, omega, n_low, n_max)[0].d

    n = 200_000
    d = np.asarray(jax.lax.map(d_of, jax.random.split(jax.random.PRNGKey(2), n), batch_size=4096))
    for t, pfa in zip(thr, (1e-2, 1e-3), strict=True):
        rate = np.mean(d >= t)
        assert 0.75 * pfa < rate < 1.33 * pfa, (pfa, rate)


@pytest.fixture(scope="module")
def marked():
    v, f = bumpy_blob(4)
    return embed(Mesh(vertices=v, faces=f), KEY, PARAMS)


def test_default_detector_is_the_ratio_and_unchanged(marked):
    assert Params().detector == "ratio" and Params().reliability_noise is None
    assert Params(detector="ratio") == Params()
    det = detect(marked, KEY, PARAMS)
    an = analyzer_for(marked.n_vertices, marked.faces, PARAMS)
    a = an.analyze(np.array(marked.vertices[an.vertices]), key_streams(KEY), require_all=False)
    assert det == detection_from_coeffs(a.coeffs, a.patch_ids, key_streams(KEY), PARAMS)
    with pytest.raises(ValueError, match="detector"):
        Params(detector="nope")
    with pytest.raises(ValueError, match="detector"):
        Params(detector="weighted", analysis="surface")


def test_weighted_detector_end_to_end(marked):
    det = detect(marked, KEY, WEIGHTED)
    assert det.watermarked and det.d_low >= 0.99 and det.log10_pfa_low < -5
    assert det.d_low >= det.threshold_low > 0.5
    base = detect(marked, KEY, PARAMS)
    assert det.d_high == base.d_high  # D_H is D_H
    wrong = [detect(marked, f"wrong {i}", WEIGHTED) for i in range(3)]
    assert not any(d.watermarked for d in wrong)
    assert all((d.d_low >= d.threshold_low) == d.watermarked for d in wrong)
    # a fixed s gives the same statistic as the blind one when it is that value
    an = analyzer_for(marked.n_vertices, marked.faces, WEIGHTED)
    assert isinstance(an, Analyzer)
    a = an.analyze(np.array(marked.vertices[an.vertices]), key_streams("wrong 0"), False)
    s = R.noise_scale(a.jacobi[2], an.faces)
    fixed = detect(marked, "wrong 0", WEIGHTED.replace(reliability_noise=s))
    assert fixed.d_low == pytest.approx(wrong[0].d_low, abs=1e-12)
