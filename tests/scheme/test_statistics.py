"""Tests of the detection statistics (jaxmark.scheme.statistics and the modules it re-exports)
against numpy references (paper eqs 55-71, App. A, C)."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.integrate
import scipy.optimize
import scipy.special
import scipy.stats

import jaxmark  # noqa: F401  (float64)
from jaxmark.scheme import keys, lattice, tail
from jaxmark.scheme.bands import band_masks
from jaxmark.scheme.batch_detection import batch_detection_ratio
from jaxmark.scheme.detection_ratio import detection_ratio, quantization_residuals
from jaxmark.scheme.gaussian import (
    detection_sigma,
    false_alarm_probability,
    log10_false_alarm_probability,
    threshold_for_log10_pfa,
    threshold_for_pfa,
)
from jaxmark.scheme.h0_sequences import random_watermarks
from jaxmark.scheme.normal import inverse_log_ndtr, log_ndtr
from jaxmark.scheme.roc import empirical_eer, empirical_roc, gaussian_eer, gaussian_eer_threshold
from jaxmark.scheme.tail import h0_v_moments, log_tail_saddlepoint, threshold_for_pfa_saddlepoint

T_MIN = 0.005
C = 0.01
N_MAX = 12
N_COEF = (N_MAX + 1) ** 2
K = 7
DEG, ORD = keys.degree_order(N_MAX)
USED = keys.watermark_mask(N_MAX)
LN10 = math.log(10.0)


# ---------------------------------------------------------------------------
# numpy references
# ---------------------------------------------------------------------------


def ref_quantize(z, c, t_min):
    """Eq. 46 with the cell index found by walking up the edges of eq. 42."""
    z = np.asarray(z, float)
    c = np.broadcast_to(c, z.shape)
    a = np.abs(z)
    L = np.log1p(c) - np.log1p(-c)
    j = np.where(a >= t_min, 1, 0)
    while True:
        step = (j >= 1) & (a >= t_min * np.exp(j * L))
        if not step.any():
            break
        j = j + step
    q = t_min * np.exp(j * L) * (1 - c)
    return np.where(j >= 1, np.sign(z) * q, z)


def ref_detection(u, w, c, t_min, n_low, n_high):
    """D_L, D_H, |S_L|, |S_H|, sigma_L, sigma_H by eqs 55-62, coefficient by coefficient."""
    c = np.broadcast_to(c, u.shape)
    out = {}
    for band, lo, hi in (("low", 1, n_low), ("high", n_low + 1, n_high)):
        num = den = sq = 0.0
        count = 0
        for i in range(u.shape[0]):
            for p in range(u.shape[1]):
                n, m = DEG[p], ORD[p]
                if not (lo <= n <= hi) or (n + m) % 2:
                    continue
                s = 1 - c[i, p] * w[i, p]
                if abs(u[i, p] * s) < t_min:  # qu in P^0: not in S_F (eq. 62)
                    continue
                qu = ref_quantize(u[i, p] * s, c[i, p], t_min) / s  # eq. 55
                z = u[i, p] - qu  # eq. 58
                v = 1 - abs(z * (1 - c[i, p])) / abs(qu * c[i, p])  # eq. 60
                num += abs(u[i, p]) * v
                den += abs(u[i, p])
                sq += u[i, p] ** 2
                count += 1
        out[band] = (
            num / den if count else np.nan,
            count,
            np.sqrt(sq / 12) / den if count else np.nan,
        )
    return out


def realistic_coeffs(rng, k=K, scale=0.1):
    """|u_nm| ~ 0.1 / (1 + n)^1.5 with random sign and spread."""
    return rng.normal(size=(k, N_COEF)) * scale / (1.0 + DEG) ** 1.5


def random_w(rng, shape):
    return np.where(USED, rng.uniform(-1, 1, shape), 0.0)


# ---------------------------------------------------------------------------
# Residuals and D
# ---------------------------------------------------------------------------


def test_v_in_unit_interval_and_one_on_embedded_coefficients():
    rng = np.random.default_rng(0)
    u = realistic_coeffs(rng)
    w = random_w(rng, u.shape)
    c = rng.uniform(0.005, 0.05, N_COEF)
    # under H0 (w unrelated to u): v in (0, 1] (eq. 75)
    _, _, v, inl = map(np.asarray, quantization_residuals(u, w, c, T_MIN))
    assert inl.sum() > 200
    assert np.all(v[inl] > 0) and np.all(v[inl] <= 1)
    assert np.all(np.isnan(v[~inl]))
    assert v[inl].min() < 0.02 and v[inl].max() > 0.98  # the whole range is visited
    # on freshly embedded coefficients: z = 0 and v = 1 exactly
    wu, moved = lattice.embed_coefficients(u, w, c, T_MIN, mask=USED)
    qu, z, v1, inl1 = map(np.asarray, quantization_residuals(wu, w, c, T_MIN))
    sel = inl1 & USED
    np.testing.assert_array_equal(sel, np.asarray(moved))
    np.testing.assert_array_equal(v1[sel], 1.0)
    np.testing.assert_array_equal(z[sel], 0.0)


def test_d_is_one_without_attack_eq70():
    rng = np.random.default_rng(1)
    u = realistic_coeffs(rng)
    w = keys.watermark_sequence(keys.key_streams("eq70"), K, N_MAX)
    wu, _ = lattice.embed_coefficients(u, w, C, T_MIN, mask=USED)
    st = detection_ratio(wu, w, C, T_MIN, 5, 12, pfa_model="gaussian")
    assert float(st.d_low) == 1.0 and float(st.d_high) == 1.0
    # the Gaussian H0 model then gives Pfa = Phi(-(1/2) / sigma)
    for lp, sig in (
        (st.log10_pfa_low, st.sigma_low),
        (st.log10_pfa_high, st.sigma_high),
    ):
        np.testing.assert_allclose(lp, scipy.special.log_ndtr(-0.5 / float(sig)) / LN10, rtol=1e-12)
        assert float(lp) < -10
    # the saddlepoint model (default): D <= 1 and P(D = 1) = 0
    sp = detection_ratio(wu, w, C, T_MIN, 5, 12)
    assert float(sp.log10_pfa_low) == -np.inf and float(sp.pfa_high) == 0.0
    assert float(sp.sigma_low) == float(st.sigma_low) and float(sp.d_low) == 1.0
    # the wrong key: D back near 1/2
    w2 = keys.watermark_sequence(keys.key_streams("another key"), K, N_MAX)
    st2 = detection_ratio(wu, w2, C, T_MIN, 5, 12)
    assert abs(float(st2.d_low) - 0.5) < 0.2 and float(st2.log10_pfa_low) > -3


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_detection_ratio_matches_reference(seed):
    rng = np.random.default_rng(10 + seed)
    u = realistic_coeffs(rng)
    w = random_w(rng, u.shape)
    c = [C, rng.uniform(0.002, 0.05, N_COEF), rng.uniform(0.002, 0.05, (K, N_COEF))][seed]
    n_low, n_high = [(5, 12), (3, 9), (1, 1)][seed]
    if seed == 1:  # partly watermarked, partly noisy: D between 1/2 and 1
        u, _ = lattice.embed_coefficients(u, w, c, T_MIN, mask=USED)
        u = np.asarray(u) * (1 + 0.002 * rng.normal(size=u.shape))
    st = detection_ratio(u, w, c, T_MIN, n_low, n_high, pfa_model="gaussian")
    sp = detection_ratio(u, w, c, T_MIN, n_low, n_high)  # saddlepoint, the default
    ref = ref_detection(np.asarray(u), w, c, T_MIN, n_low, n_high)
    u = np.asarray(u)
    cb = np.broadcast_to(c, u.shape)
    in_lattice = np.abs(u * (1 - cb * w)) >= T_MIN
    for band, lo, hi in (("low", 1, n_low), ("high", n_low + 1, n_high)):
        d, count, sigma = ref[band]
        np.testing.assert_allclose(getattr(st, f"d_{band}"), d, rtol=1e-12)
        assert int(getattr(st, f"n_{band}_used")) == count
        if count == 0:  # (1, 1): L_H is empty
            assert float(getattr(st, f"log10_pfa_{band}")) == 0.0
            assert float(getattr(sp, f"log10_pfa_{band}")) == 0.0
            continue
        np.testing.assert_allclose(getattr(st, f"sigma_{band}"), sigma, rtol=1e-12)
        np.testing.assert_allclose(getattr(sp, f"sigma_{band}"), sigma, rtol=1e-12)
        np.testing.assert_allclose(
            getattr(st, f"log10_pfa_{band}"),
            scipy.special.log_ndtr(-(d - 0.5) / sigma) / LN10,
            rtol=1e-10,
        )
        # saddlepoint: the tail for S_F's weights and each coefficient's own c
        sel = in_lattice & USED & (DEG >= lo) & (DEG <= hi)
        want = log_tail_saddlepoint(d, np.abs(u), sel, cb) / LN10
        np.testing.assert_allclose(getattr(sp, f"log10_pfa_{band}"), want, rtol=1e-9)
        assert float(getattr(sp, f"log10_pfa_{band}")) < 0
        assert 0 < d <= 1  # eq. 63
    if seed == 1:
        assert 0.55 < float(st.d_low) < 0.999


def test_s_f_uses_the_lattice_condition_not_the_unscaled_magnitude():
    # |u| >= t_min but |u (1 - c w)| < t_min: not in S_F (qu = u', z = 0 would fake v = 1)
    u = np.zeros((1, 4))
    u[0, 1] = T_MIN * 1.001  # (n, m) = (1, -1)
    w = np.zeros((1, 4))
    w[0, 1] = 1.0  # s = 1 - c < 1
    st = detection_ratio(u, w, 0.01, T_MIN, 1, 1)
    assert int(st.n_low_used) == 0
    w[0, 1] = -1.0
    st = detection_ratio(u, w, 0.01, T_MIN, 1, 1)
    assert int(st.n_low_used) == 1


def test_empty_band_convention():
    u = np.full((K, N_COEF), 1e-4)  # all below t_min
    w = random_w(np.random.default_rng(3), u.shape)
    st = detection_ratio(u, w, C, T_MIN, 5, 12)
    assert np.isnan(float(st.d_low)) and np.isnan(float(st.d_high))
    assert float(st.pfa_low) == 1.0 and float(st.log10_pfa_high) == 0.0
    assert int(st.n_low_used) == 0 and int(st.n_high_used) == 0
    assert np.isnan(float(st.sigma_low))


def test_detection_input_validation():
    u = np.zeros((K, N_COEF))
    with pytest.raises(ValueError):
        detection_ratio(u, u, C, T_MIN, 0, 12)
    with pytest.raises(ValueError):
        detection_ratio(u, u, C, T_MIN, 5, 13)
    with pytest.raises(ValueError):
        detection_ratio(u[:, :-1], u[:, :-1], C, T_MIN, 5, 12)
    with pytest.raises(ValueError, match="pfa_model"):
        detection_ratio(u, u, C, T_MIN, 5, 12, pfa_model="clt")


# ---------------------------------------------------------------------------
# H0: Appendix C
# ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def h0_sample():
    """20,000 detections of random keys against one fixed random object."""
    rng = np.random.default_rng(42)
    u = realistic_coeffs(rng)
    w = np.where(USED, rng.uniform(-1, 1, (20_000, K, N_COEF)), 0.0)
    det = jax.jit(
        jax.vmap(lambda ww: detection_ratio(u, ww, C, T_MIN, 5, 12, pfa_model="gaussian"))
    )
    return u, det(w)


def test_h0_mean_and_std_of_d(h0_sample):
    u, st = h0_sample
    n = st.d_low.shape[0]
    mean_v, var_v = map(float, h0_v_moments(C))
    for band in ("low", "high"):
        d = np.asarray(getattr(st, f"d_{band}"))
        sigma = np.asarray(getattr(st, f"sigma_{band}"))
        # the weights barely depend on w, so sigma is almost one number
        assert np.ptp(sigma) < 0.05 * sigma.mean()
        se = d.std() / math.sqrt(n)
        # paper: E[D] = 1/2 (eq. 84); the cells' asymmetry adds about c / 2 (documented)
        assert abs(d.mean() - 0.5) < C / 2 + 5 * se
        assert abs(d.mean() - mean_v) < 5 * se
        # Var[D] = sum|u|^2 / (12 (sum|u|)^2), up to Var[v] = 1/12 - O(c)
        rel_se = 1 / math.sqrt(2 * n)
        np.testing.assert_allclose(d.std(), sigma.mean(), rtol=5 * rel_se + 0.02)
        np.testing.assert_allclose(d.std(), sigma.mean() * math.sqrt(12 * var_v), rtol=5 * rel_se)
        # and it is the right order: not the std of a single v
        assert d.std() < 0.2


def test_h0_rate_above_threshold():
    rng = np.random.default_rng(5)
    u = realistic_coeffs(rng)
    B = 400_000
    rw = random_watermarks(jax.random.key(11), B, K, N_MAX)
    dl, dh = map(np.asarray, batch_detection_ratio(u, rw, C, T_MIN, 5, 12))
    st = detection_ratio(u, rw.materialize(0, 1)[0], C, T_MIN, 5, 12)
    for d, sigma in ((dl, st.sigma_low), (dh, st.sigma_high)):
        for pfa in (1e-2, 1e-3):
            thr = float(threshold_for_pfa(pfa, sigma))
            rate = np.mean(d >= thr)
            assert pfa / 2 < rate < 2 * pfa, (pfa, rate)


# ---------------------------------------------------------------------------
# Pfa and thresholds in log space
# ---------------------------------------------------------------------------


def test_pfa_matches_scipy_where_representable_and_stays_exact_in_the_tail():
    sigma = 0.03
    z = np.linspace(-5, 37, 400)  # ndtr(-37) ~ 6e-300
    d = 0.5 + z * sigma
    want = scipy.special.ndtr(-z)
    np.testing.assert_allclose(false_alarm_probability(d, sigma), want, rtol=1e-12)
    np.testing.assert_allclose(
        log10_false_alarm_probability(d, sigma), np.log10(want), rtol=1e-13, atol=1e-15
    )
    zt = np.array([40.0, 100.0, 1e3, 1e5])
    lt = np.asarray(log10_false_alarm_probability(0.5 + zt * sigma, sigma))
    assert np.all(np.isfinite(lt))
    np.testing.assert_allclose(lt, scipy.special.log_ndtr(-zt) / LN10, rtol=1e-13)
    # jaxmark's log_ndtr against scipy over the whole tail, joins included
    x = -np.concatenate([np.linspace(0, 60, 6001), np.geomspace(60, 1e150, 300)])
    np.testing.assert_allclose(log_ndtr(x), scipy.special.log_ndtr(x), rtol=2e-15)
    asym = (-(zt**2) / 2 - np.log(zt) - 0.5 * np.log(2 * np.pi)) / LN10  # Mills ratio
    np.testing.assert_allclose(lt[1:], asym[1:], rtol=1e-4)
    assert lt[-1] < -2e9


def test_threshold_for_pfa_round_trip():
    sigma = np.array([0.02, 0.05])
    for pfa in (0.3, 1e-2, 1e-3, 1e-10, 1e-100, 1e-300):
        t = np.asarray(threshold_for_pfa(pfa, sigma))
        np.testing.assert_allclose(t, 0.5 - sigma * scipy.special.ndtri(pfa), rtol=1e-13)
        np.testing.assert_allclose(
            log10_false_alarm_probability(t, sigma), math.log10(pfa), rtol=1e-9
        )
    for lp in (-0.5, -2.0, -50.0, -299.0, -301.0, -400.0, -5000.0, -1e6):
        t = np.asarray(threshold_for_log10_pfa(lp, sigma))
        assert np.all(np.isfinite(t)) and np.all(t >= 0.5)
        np.testing.assert_allclose(log10_false_alarm_probability(t, sigma), lp, rtol=1e-11)
    # both routes agree where both work
    np.testing.assert_allclose(
        threshold_for_log10_pfa(-3.0, 0.03),
        threshold_for_pfa(1e-3, 0.03),
        rtol=1e-13,
    )


def _sample_with(mu, sd, n, rng):
    x = rng.normal(size=n)
    x = (x - x.mean()) / x.std(ddof=1)
    return mu + sd * x


def test_gaussian_eer_equal_variances_closed_form():
    rng = np.random.default_rng(8)
    sd = 0.03
    d0 = _sample_with(0.5, sd, 1000, rng)
    for target_log10 in (-2.0, -35.0, -200.0, -400.0):
        # choose mu1 so that Phi(-(mu1 - mu0) / (2 sd)) = 10^target
        x = float(inverse_log_ndtr(target_log10 * LN10))
        mu1 = 0.5 - 2 * sd * x
        d1 = _sample_with(mu1, sd, 500, rng)
        res = gaussian_eer(d0, d1)
        want = scipy.special.log_ndtr(-(d1.mean() - d0.mean()) / (2 * sd)) / LN10
        np.testing.assert_allclose(res.log10_eer, want, rtol=1e-10)
        np.testing.assert_allclose(res.log10_eer, target_log10, rtol=1e-9)
        if target_log10 > -300:
            assert float(res.eer) > 0
            np.testing.assert_allclose(res.eer, 10.0**want, rtol=1e-8)


def test_gaussian_eer_unequal_variances_solves_pfa_equal_pfr():
    rng = np.random.default_rng(9)
    d0 = _sample_with(0.5, 0.02, 800, rng)
    d1 = _sample_with(0.95, 0.06, 300, rng)
    res = gaussian_eer(d0, d1)
    t = float(gaussian_eer_threshold(d0, d1))

    def log_gap(tt):
        lpfa = scipy.special.log_ndtr(-(tt - 0.5) / 0.02)
        lpfr = scipy.special.log_ndtr((tt - 0.95) / 0.06)
        return lpfa - lpfr

    t_root = scipy.optimize.brentq(log_gap, 0.5, 0.95, xtol=1e-15)
    np.testing.assert_allclose(t, t_root, rtol=1e-12)
    np.testing.assert_allclose(
        res.log10_eer, scipy.special.log_ndtr(-(t_root - 0.5) / 0.02) / LN10, rtol=1e-9
    )
    # degenerate H1 (no attack: every D = 1)
    res1 = gaussian_eer(d0, np.ones(10))
    want1 = scipy.special.log_ndtr(-(1 - d0.mean()) / d0.std(ddof=1)) / LN10
    np.testing.assert_allclose(res1.log10_eer, want1, rtol=1e-12)
    assert float(gaussian_eer(np.ones(4), np.ones(2)).eer) == 0.5
    assert float(gaussian_eer(np.ones(4), np.full(2, 0.5)).eer) == 1.0
    with pytest.raises(ValueError):
        gaussian_eer(d0, [1.0])


def test_empirical_roc_against_brute_force():
    rng = np.random.default_rng(12)
    d0 = rng.normal(0.5, 0.05, 300)
    d1 = np.concatenate([rng.normal(0.7, 0.1, 199), [d0[3]]])  # a tie across samples
    roc = empirical_roc(d0, d1)
    thr, pfa, pfr = map(np.asarray, roc)
    assert thr.shape == (502,) and thr[0] == -np.inf and thr[-1] == np.inf
    assert np.all(np.diff(thr) >= 0)
    np.testing.assert_allclose(pfa, [(d0 >= t).mean() for t in thr], rtol=1e-15, atol=0)
    np.testing.assert_allclose(pfr, [(d1 < t).mean() for t in thr], rtol=1e-15, atol=0)
    assert pfa[0] == 1 and pfr[0] == 0 and pfa[-1] == 0 and pfr[-1] == 1
    eer = float(empirical_eer(roc))
    brute = min(max((d0 >= t).mean(), (d1 < t).mean()) for t in thr)
    np.testing.assert_allclose(eer, brute, rtol=1e-15)
    assert 0.01 < eer < 0.3


# ---------------------------------------------------------------------------
# Batch detection and the on-the-fly watermarks
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("block_size", [4, 64])
def test_batch_equals_loop_over_detection_ratio(block_size):
    rng = np.random.default_rng(20)
    u = realistic_coeffs(rng)
    c = rng.uniform(0.005, 0.03, N_COEF)
    rw = random_watermarks(jax.random.key(3), 13, K, N_MAX)
    W = np.asarray(rw.materialize())
    # make a few sequences the embedded one: D = 1 there
    u_marked, _ = lattice.embed_coefficients(u, W[5], c, T_MIN, mask=USED)
    for coeffs in (u, np.asarray(u_marked)):
        loop = [detection_ratio(coeffs, W[b], c, T_MIN, 5, 12) for b in range(13)]
        want_l = np.array([float(s.d_low) for s in loop])
        want_h = np.array([float(s.d_high) for s in loop])
        for wb in (rw, W):
            dl, dh = batch_detection_ratio(coeffs, wb, c, T_MIN, 5, 12, block_size=block_size)
            assert dl.shape == (13,) and dh.shape == (13,)
            np.testing.assert_allclose(dl, want_l, rtol=0, atol=1e-13)
            np.testing.assert_allclose(dh, want_h, rtol=0, atol=1e-13)
    assert abs(want_l[5] - 1.0) < 1e-13


def test_batch_empty_band_and_validation():
    u = np.full((2, 25), 1e-4)
    rw = random_watermarks(jax.random.key(0), 5, 2, 4)
    dl, dh = batch_detection_ratio(u, rw, C, T_MIN, 2, 4)
    assert np.all(np.isnan(dl)) and np.all(np.isnan(dh))
    with pytest.raises(ValueError):
        batch_detection_ratio(np.zeros((3, 25)), rw, C, T_MIN, 2, 4)
    with pytest.raises(ValueError):
        batch_detection_ratio(u, np.zeros((5, 2, 16)), C, T_MIN, 2, 4)


def test_random_watermarks_layout_and_consistency():
    key = jax.random.key(123)
    rw = random_watermarks(key, 50, K, N_MAX)
    assert rw.shape == (50, K, N_COEF) and len(rw) == 50
    assert "seed=<hidden>" in repr(rw)
    W = np.asarray(rw.materialize())
    assert W.shape == (50, K, N_COEF) and W.dtype == np.float64
    assert np.all(W[:, :, ~USED] == 0)
    assert np.all((W[:, :, USED] >= -1) & (W[:, :, USED] < 1))
    # entries depend on (seed, b, i, p) only
    np.testing.assert_array_equal(random_watermarks(key, 7, K, N_MAX).materialize(), W[:7])
    np.testing.assert_array_equal(rw.materialize(20, 30), W[20:30])
    small = np.asarray(random_watermarks(key, 50, 2, 4).materialize())
    np.testing.assert_array_equal(small, W[:, :2, :25] * keys.watermark_mask(4))
    other = np.asarray(random_watermarks(jax.random.key(124), 50, K, N_MAX).materialize())
    assert np.mean(other[:, :, USED] == W[:, :, USED]) == 0


def test_random_watermarks_are_uniform_and_uncorrelated():
    rw = random_watermarks(jax.random.key(5), 4000, K, N_MAX)
    W = np.asarray(rw.materialize())[:, :, USED]  # (B, K, 90)
    flat = W.reshape(-1)
    assert scipy.stats.kstest(flat, "uniform", args=(-1, 2)).pvalue > 1e-3
    np.testing.assert_allclose(flat.mean(), 0, atol=5 * math.sqrt(1 / 3 / flat.size))
    np.testing.assert_allclose(flat.var(), 1 / 3, rtol=0.01)
    # neighbours in b, in the patch and in the coefficient index are uncorrelated
    lim = 5 / math.sqrt(W[1:].size)
    for a, b in ((W[1:], W[:-1]), (W[:, 1:], W[:, :-1]), (W[:, :, 1:], W[:, :, :-1])):
        r = np.corrcoef(a.reshape(-1), b.reshape(-1))[0, 1]
        assert abs(r) < lim
    # the low bit of the integer behind w is fair (no lattice structure)
    bits = np.round((flat + 1) / 2 * 2**53).astype(np.uint64) & np.uint64(1)
    assert abs(bits.mean() - 0.5) < 5 * 0.5 / math.sqrt(flat.size)


def test_random_watermarks_validation():
    with pytest.raises(ValueError):
        random_watermarks(jax.random.key(0), 0, K, N_MAX)
    with pytest.raises(ValueError):
        random_watermarks(jax.random.key(0), 10, K, 300)
    with pytest.raises(TypeError):
        random_watermarks(jax.random.key(0), 10.0, K, N_MAX)
    # a secret is accepted like in key_streams
    a = random_watermarks("secret", 3, 1, 2).materialize()
    b = random_watermarks(keys.derive_key("secret"), 3, 1, 2).materialize()
    np.testing.assert_array_equal(a, b)


def test_jittable_and_vmappable():
    rng = np.random.default_rng(30)
    u = realistic_coeffs(rng)
    w = random_w(rng, (3, K, N_COEF))
    f = jax.jit(jax.vmap(lambda ww: detection_ratio(u, ww, C, T_MIN, 5, 12).d_low))
    got = np.asarray(f(w))
    want = [float(detection_ratio(u, w[b], C, T_MIN, 5, 12).d_low) for b in range(3)]
    np.testing.assert_allclose(got, want, rtol=1e-14)
    assert jnp.asarray(got).dtype == jnp.float64


# ---------------------------------------------------------------------------
# Saddlepoint H0 tail: numpy references for the in-cell v model
# ---------------------------------------------------------------------------


def v_model(c):
    """a = (1-c)/(1+c), b = 1 - a and the densities of v: 1/(1+a) on (0, b], 2/(1+a) on (b, 1]."""
    a = (1 - c) / (1 + c)
    return a, 1 - a, 1 / (1 + a), 2 / (1 + a)


def tail1(x, c):
    """P(v >= x) of one v: piecewise linear."""
    _, b, lo_dens, hi_dens = v_model(c)
    x = np.clip(x, 0.0, 1.0)
    return np.where(x <= b, 1 - lo_dens * x, hi_dens * (1 - x))


def _rect_tail(x, p, q, r, s):
    """Area of {(y1, y2) in [p, q] x [r, s]: y1 + y2 >= x}."""

    def g(z):
        return np.maximum(z, 0.0) ** 2 / 2

    return (q - p) * (s - r) - (g(x - p - r) - g(x - q - r) - g(x - p - s) + g(x - q - s))


def tail2_equal(d, c):
    """P((v1 + v2)/2 >= d) in closed form: the density is alpha (1_(0,1] + 1_(b,1])."""
    _, b, alpha, _ = v_model(c)
    x = 2 * np.asarray(d, float)
    return alpha**2 * (
        _rect_tail(x, 0, 1, 0, 1) + 2 * _rect_tail(x, 0, 1, b, 1) + _rect_tail(x, b, 1, b, 1)
    )


def log_simplex_tail(d, w, c):
    """ln P(sum w v >= d sum w), exact when 1 - d <= a * min(w) / sum(w) (all 1 - v_i < a):
    the density is (2/(1+a))^n there, so P = (2/(1+a))^n (1-d)^n / (n! prod w_i), w normalised."""
    a, _, _, hi_dens = v_model(c)
    w = np.asarray(w, float) / np.sum(w)
    assert 1 - d <= a * w.min()
    n = w.size
    return n * math.log(hi_dens) + n * math.log1p(-d) - math.lgamma(n + 1) - np.log(w).sum()


def quad_moments(s, c):
    """E[v^k e^{s v - top}] for k = 0, 1, 2 by quadrature of the density (top = max(s, 0))."""
    _, b, lo_dens, hi_dens = v_model(c)
    top = max(s, 0.0)
    out = []
    for k in range(3):
        total = 0.0
        for dens, lo, hi in ((lo_dens, 0.0, b), (hi_dens, b, 1.0)):

            def f(v, k=k, dens=dens):
                return v**k * dens * np.exp(s * v - top)

            total += scipy.integrate.quad(f, lo, hi, epsabs=0, epsrel=1e-13, limit=200)[0]
        out.append(total)
    return out


def draw_v(rng, shape, c):
    """v = 1 - |y|, y uniform on [-a, 1): the in-cell model of h0_v_moments."""
    a = (1 - c) / (1 + c)
    return 1 - np.abs(rng.random(shape) * (1 + a) - a)


def _log_expm1_over(x):
    """ln(expm1(x) / x) for x >= 0."""
    x = np.asarray(x, float)
    big, small = x > 30, x < 1e-8
    xb = np.where(big | small, 1.0, x)
    mid = np.log(np.expm1(xb) / xb)
    xl = np.where(big, x, 1.0)
    return np.where(big, xl - np.log(xl) + np.log1p(-np.exp(-xl)), np.where(small, x / 2, mid))


def np_log_mgf_pieces(s, c):
    """ln of the two parts of E e^{s v} (s >= 0): over (0, b] and over (b, 1]."""
    _, b, lo_dens, hi_dens = v_model(c)
    s = np.asarray(s, float)
    lp1 = math.log(lo_dens * b) + _log_expm1_over(s * b)
    lp2 = math.log(hi_dens * (1 - b)) + s * b + _log_expm1_over(s * (1 - b))
    return lp1, lp2


def np_cgf_d(theta, w, c):
    lp1, lp2 = np_log_mgf_pieces(theta * w, c)
    return np.logaddexp(lp1, lp2).sum()


def tilted_draws(rng, s, c, size):
    """(size, n) draws of v_i with density f(v) e^{s_i v} / E e^{s_i v} (s_i >= 0), by inversion."""
    _, b, _, _ = v_model(c)
    lp1, lp2 = np_log_mgf_pieces(s, c)
    first = rng.random((size, s.size)) < 1 / (1 + np.exp(lp2 - lp1))
    u = rng.random((size, s.size))
    lo = np.where(first, 0.0, b)
    width = np.where(first, b, 1 - b)
    x = s * width
    big, small = x > 30, x < 1e-9
    xm = np.where(big | small, 1.0, x)
    lg = np.where(big, x + np.log(u + (1 - u) * np.exp(-x)), np.log1p(u * np.expm1(xm)))
    return lo + width * np.where(small, u, lg / np.where(small, 1.0, x))


def importance_tail(rng, w, d, c, n_draws):
    """P(D >= d) by exponential tilting at the (numpy, finite-difference) saddlepoint:
    mean of 1{D >= d} exp(K_D(theta) - theta D) under the tilted law. Returns (P, rel. s.e.)."""
    w = np.asarray(w, float) / np.sum(w)
    h = 1e-6

    def dk(th):
        return (np_cgf_d(th + h, w, c) - np_cgf_d(th - h, w, c)) / (2 * h) - d

    theta = scipy.optimize.brentq(dk, 1e-3, 1e7, xtol=1e-10, rtol=1e-12)
    k = np_cgf_d(theta, w, c)
    dd = tilted_draws(rng, theta * w, c, n_draws) @ w
    lr = np.where(dd >= d, np.exp(k - theta * dd), 0.0)
    return lr.mean(), lr.std() / math.sqrt(n_draws) / lr.mean()


def tail_pair(x, w1, w2, c):
    """P(w1 v1 + w2 v2 >= x) exactly: each density is alpha (1_(0,1] + 1_(b,1]) (rectangles)."""
    _, b, alpha, _ = v_model(c)
    pieces = ((0.0, 1.0), (b, 1.0))
    total = sum(_rect_tail(x, w1 * p, w1 * q, w2 * r, w2 * s) for p, q in pieces for r, s in pieces)
    return alpha * alpha / (w1 * w2) * total


def brute_force_tail(rng, w, thresholds, c, n_draws, chunk=100_000):
    """Plain Monte Carlo of D = sum w v / sum w at several thresholds.

    Returns (plain, cond, cond_se): the share of draws with D >= T, and the
    same probability conditioned on all v but those of the two largest weights
    (their exact joint tail, :func:`tail_pair`: unbiased, smaller variance),
    with its relative standard error.
    """
    w = np.asarray(w, float)
    order = np.argsort(w)
    w1, w2, rest, total = w[order[-1]], w[order[-2]], w[order[:-2]], w.sum()
    thresholds = np.asarray(thresholds, float)
    hits = np.zeros(thresholds.size)
    s1 = np.zeros(thresholds.size)
    s2 = np.zeros(thresholds.size)
    for _ in range(n_draws // chunk):
        r = draw_v(rng, (chunk, rest.size), c) @ rest
        d = (r + w1 * draw_v(rng, chunk, c) + w2 * draw_v(rng, chunk, c)) / total
        for k, t in enumerate(thresholds):
            hits[k] += np.count_nonzero(d >= t)
            p = tail_pair(t * total - r, w1, w2, c)
            s1[k] += p.sum()
            s2[k] += (p * p).sum()
    m = s1 / n_draws
    return hits / n_draws, m, np.sqrt((s2 / n_draws - m * m) / n_draws) / m


def log_uniform_weights(n, seed):
    return 10 ** np.random.default_rng(seed).uniform(0, 2, n)  # 2 decades: a few dominate


LEVELS = np.array([1e-1, 1e-2, 1e-3, 1e-4])
N_PAD, D_PAD = 160, 1536  # one compiled shape for most calls below (the machine is shared)


def _pad(w, c, mask):
    w = np.asarray(w, float)
    n = w.size
    assert n <= N_PAD
    wp = np.zeros(N_PAD)
    wp[:n] = w
    cp = np.full(N_PAD, 0.5)
    cp[:n] = np.broadcast_to(c, w.shape)
    mp = np.zeros(N_PAD, bool)
    mp[:n] = True if mask is None else mask
    return wp, mp, cp


def sp_tail(d, w, c=C, mask=None):
    """log_tail_saddlepoint with the weights padded (masked) to N_PAD and d to D_PAD."""
    d = np.atleast_1d(np.asarray(d, float))
    assert d.ndim == 1 and d.size <= D_PAD
    dp = np.full(D_PAD, 0.5)
    dp[: d.size] = d
    return np.asarray(log_tail_saddlepoint(dp, *_pad(w, c, mask)))[: d.size]


def sp_threshold(p, w, c=C, mask=None):
    p = np.atleast_1d(np.asarray(p, float))
    assert p.size <= 16
    pp = np.full(16, 0.5)
    pp[: p.size] = p
    return np.asarray(threshold_for_pfa_saddlepoint(pp, *_pad(w, c, mask)))[: p.size]


# ---------------------------------------------------------------------------
# Saddlepoint H0 tail: tests
# ---------------------------------------------------------------------------


def test_v_model_moments_cgf_and_quantizer():
    # the constants of the model against h0_v_moments
    for c in (0.001, 0.01, 0.2, 0.7):
        a, b, l1a, m, coef = tail._v_constants(c)
        mean_v, var_v = map(float, h0_v_moments(c))
        np.testing.assert_allclose([float(m), 2 * float(coef[0])], [mean_v, var_v], rtol=1e-14)
        # K(s) of the pieces against quadrature of the density
        for s in (-300.0, -40.0, -2.5, -2.0, -1e-3, 0.0, 1e-7, 0.7, 2.0, 2.5, 30.0, 900.0):
            ref, kc, dk, k2 = (
                float(x) for x in tail._cgf_terms(jnp.float64(s), a, b, l1a, m, coef)
            )
            m0, m1, m2 = quad_moments(s, c)
            np.testing.assert_allclose(
                kc + s * ref, math.log(m0) + max(s, 0.0), rtol=1e-12, atol=1e-14
            )
            np.testing.assert_allclose(dk + ref, m1 / m0, rtol=1e-10, atol=1e-15)
            np.testing.assert_allclose(k2, m2 / m0 - (m1 / m0) ** 2, rtol=1e-7, atol=1e-15)
    # the model against the quantizer: x = |u'|(1 - c w), w uniform, u' log-uniform
    rng = np.random.default_rng(4)
    u = 10 ** rng.uniform(-2, 0, 200_000)
    _, _, v, ok = quantization_residuals(u, rng.uniform(-1, 1, u.size), C, 1e-3)
    v = np.asarray(v)[np.asarray(ok)]
    _, b, lo_dens, hi_dens = v_model(C)
    mean_v, var_v = map(float, h0_v_moments(C))
    se = math.sqrt(var_v / v.size)
    assert abs(v.mean() - mean_v) < 4 * se and abs(v.var() / var_v - 1) < 0.01
    h, edges = np.histogram(v, bins=[0, b, 0.25, 0.5, 0.75, 1.0])
    np.testing.assert_allclose(h / v.size / np.diff(edges), [lo_dens] + [hi_dens] * 4, rtol=0.05)


def test_saddlepoint_single_weight_against_exact_tail():
    d = np.linspace(0.0005, 0.9995, 1999)[::2]
    for c in (0.001, 0.01, 0.2):
        rel = np.exp(sp_tail(d, [3.7], c)) / tail1(d, c) - 1
        # Lugannani-Rice for one piecewise-uniform variable: at most 10.5% off
        # (largest near d = 0.8; e/sqrt(2 pi) - 1 = 8.4% in the limit d -> 1)
        assert np.abs(rel).max() < 0.11, (c, np.abs(rel).max())
        assert np.abs(rel[np.abs(d - 0.5) < 0.1]).max() < 0.05


def test_saddlepoint_two_equal_weights_against_convolution():
    d = np.linspace(0.0005, 0.9995, 1999)[::2]
    rel = np.exp(sp_tail(d, [1.0, 1.0])) / tail2_equal(d, C) - 1
    assert np.abs(rel).max() < 0.07  # measured 6.0%, near d = 0.84
    # the closed form itself against a direct simulation
    dd = draw_v(np.random.default_rng(8), (400_000, 2), C).mean(axis=1)
    for x in (0.2, 0.5, 0.8, 0.95):
        pe = float(tail2_equal(x, C))
        assert abs((dd >= x).mean() - pe) < 4 * math.sqrt(pe * (1 - pe) / dd.size)
        assert float(tail_pair(2 * x, 1.0, 1.0, C)) == pytest.approx(pe, rel=1e-12)


@pytest.mark.parametrize("n", [20, 80])
def test_saddlepoint_against_brute_force_monte_carlo(n):
    """2e6 draws of the weighted sum, weights log-uniform over 2 decades; tolerance 10%.

    The Monte Carlo value is the estimate conditioned on all v but the two of the
    largest weights (unbiased); its relative s.e. is checked to be below 3.5%, so
    10% is at least 2.9 s.e. The same tolerance rejects the Gaussian with the
    exact mean and variance at 1e-3 and 1e-4 (by +24%/+63% for n = 80, more for 20).
    """
    w = log_uniform_weights(n, seed=n)
    thr = sp_threshold(LEVELS, w)
    np.testing.assert_allclose(sp_tail(thr, w), np.log(LEVELS), rtol=1e-9)
    plain, mc, se = brute_force_tail(np.random.default_rng(100 + n), w, thr, C, 2_000_000)
    mean_v, var_v = map(float, h0_v_moments(C))
    sigma = float(detection_sigma(w, None, C))
    np.testing.assert_allclose(sigma, math.sqrt(var_v * (w**2).sum()) / w.sum(), rtol=1e-13)
    gauss = scipy.special.ndtr(-(thr - mean_v) / sigma)
    report = [f"{p:.0e}: sp {p:.4e} mc {m:.4e} (plain {q:.4e}, se {e:.4f}) gauss {g:.3e}"
              for p, m, q, e, g in zip(LEVELS, mc, plain, se, gauss, strict=True)]  # fmt: skip
    print("\n".join(report))
    assert np.all(se < 0.035), report
    assert np.all(np.abs(LEVELS / mc - 1) < 0.10), report
    assert np.all(np.abs(gauss[2:] / mc[2:] - 1) > 0.10), report  # the test can fail


def test_saddlepoint_deep_tail_against_importance_sampling():
    """Exponential tilting (numpy, its own CGF) down to 1e-100; tolerance 5%."""
    rng = np.random.default_rng(5)
    w = log_uniform_weights(80, seed=80)
    levels = np.array([1e-4, 1e-10, 1e-30, 1e-100])
    for p, t in zip(levels, sp_threshold(levels, w), strict=True):
        mc, se = importance_tail(rng, w, t, C, 100_000)
        print(f"{p:.0e}: IS {mc:.4e} (se {se:.4f})")
        assert se < 0.015 and abs(p / mc - 1) < 0.05, (p, mc, se)


def test_saddlepoint_far_tail_exact_in_log_space():
    # equal weights, n = 100, d = 0.999: every 1 - v_i < a, the exact tail is a simplex volume
    lp = float(sp_tail(0.999, np.ones(100))[0])
    exact = log_simplex_tail(0.999, np.ones(100), C)
    assert np.isfinite(lp) and lp / LN10 < -250
    assert abs(lp - exact) < 1e-3  # relative 0.1% in P at ~1e-258 (Stirling: ~1/(12 n))
    # unequal weights, n = 100: the same, d just inside the exact region
    w = log_uniform_weights(100, seed=1)
    wn = w / w.sum()
    a = v_model(C)[0]
    d = 1 - np.array([0.9, 0.1, 1e-3]) * a * wn.min()
    got = sp_tail(d, w)
    want = [log_simplex_tail(x, w, C) for x in d]
    np.testing.assert_allclose(got, want, rtol=0, atol=2e-3)  # at 1e-340 .. 1e-640
    # d = 0.999 with these weights: finite, hundreds of decades below the Gaussian
    lp = float(sp_tail(0.999, w)[0])
    sigma = float(detection_sigma(w, None, C))
    gauss = scipy.special.log_ndtr(-(0.999 - float(h0_v_moments(C)[0])) / sigma)
    assert np.isfinite(lp) and lp < gauss - 100 * LN10
    # down to the last float below 1, and the limits
    lp = sp_tail([1 - 2.0**-53, 1.0, 1.5, 0.0, -1.0, np.nan], w)
    assert np.isfinite(lp[0]) and lp[0] < -1000 * LN10
    assert lp[1] == -np.inf and lp[2] == -np.inf and lp[3] == 0.0 and lp[4] == 0.0
    assert np.isnan(lp[5])


def test_saddlepoint_equal_weights_agree_with_gaussian_in_the_bulk():
    n = 1000
    z = np.linspace(-3, 3, 25)
    mean_v, var_v = map(float, h0_v_moments(C))
    sd = math.sqrt(var_v / n)
    p = np.exp(np.asarray(log_tail_saddlepoint(mean_v + z * sd, np.ones(n), None, C)))
    g = scipy.special.ndtr(-z)
    assert np.abs(p - g).max() < 5e-5  # kurtosis -1.2/n: measured 2.6e-5
    assert np.abs(p / g - 1)[np.abs(z) <= 2].max() < 0.005


def test_saddlepoint_monotone_continuous_and_conventions():
    w = log_uniform_weights(60, seed=2)
    c = np.random.default_rng(2).uniform(0.002, 0.3, w.size)  # per entry
    mod = tail._sp_model(w, None, c)
    mu, sd = float(mod.mean), math.sqrt(float(mod.var))
    d = np.sort(np.concatenate([
        np.logspace(-12, -1, 40), np.linspace(0.001, 0.999, 999), 1 - np.logspace(-15, -3, 40),
        mu + sd * np.linspace(-3e-5, 3e-5, 121),  # across the Edgeworth window at the mean
    ]))  # fmt: skip
    lp = sp_tail(d, w, c)
    assert np.all(np.isfinite(lp)) and np.all(lp <= 0)
    assert np.all(np.diff(lp) <= 0)
    near = np.abs(d - mu) < 4e-5 * sd
    step = np.abs(np.diff(np.exp(lp[near])))
    assert step.max() < 1.01 * scipy.stats.norm.pdf(0) * 5e-7  # no jump at |z| = 1e-5
    # per-entry c matters; the mask and zero weights leave entries out
    assert np.abs(sp_tail(d[::50], w, C) - lp[::50]).max() > 0.1
    mask = np.arange(w.size) < 30
    ref = sp_tail(0.7, w[:30], c[:30])
    np.testing.assert_allclose(sp_tail(0.7, w, c, mask), ref, rtol=1e-13)
    np.testing.assert_allclose(sp_tail(0.7, np.where(mask, w, 0.0), c), ref, rtol=1e-13)
    # empty: Pfa = 1 (the empty-band convention), no threshold
    none = np.zeros(w.size, bool)
    assert sp_tail(0.7, w, c, none)[0] == 0.0 and np.isnan(sp_threshold(1e-3, w, c, none)[0])
    # unpadded, scalar c, under jit and vmap over weight sets
    f = jax.jit(jax.vmap(log_tail_saddlepoint, in_axes=(None, 0, None, None)))
    ws = np.stack([w, w[::-1] * 2.0, np.ones(w.size)])
    got = np.asarray(f(0.7, ws, None, C))
    np.testing.assert_allclose(got[[0, 2]], [sp_tail(0.7, x)[0] for x in ws[[0, 2]]], rtol=1e-12)
    np.testing.assert_allclose(got[0], got[1], rtol=1e-12)  # order and scale do not matter


def test_threshold_for_pfa_saddlepoint_inverts_the_tail():
    w = log_uniform_weights(40, seed=3)
    log10_targets = np.array([-0.1, -0.301, -1.0, -3.0, -9.0, -50.0, -300.0, -600.0])
    thr = sp_threshold(log10_targets, w)
    assert np.all(np.diff(thr) > 0) and np.all((thr > 0) & (thr < 1))
    back = sp_tail(thr, w) / LN10
    np.testing.assert_allclose(back[:-1], log10_targets[:-1], rtol=1e-9)
    # at -600, 1 - T is a few ulps: T is the first float whose Pfa is <= the target
    assert sp_tail(np.nextafter(thr, 0.0), w)[-1] / LN10 > -600.0 >= back[-1]
    assert np.all(back <= log10_targets * (1 - 1e-12) + 1e-14)  # never above, to round-off
    # the two readings of the argument agree, and can be forced
    p = sp_threshold([1e-3, -3.0], w)
    assert p[0] == pytest.approx(p[1], abs=1e-14)
    wp, mp, cp = _pad(w, C, None)
    f = threshold_for_pfa_saddlepoint
    np.testing.assert_allclose(f(np.full(16, -3.0), wp, mp, cp, log10=True), p[1], atol=1e-14)
    np.testing.assert_allclose(f(np.full(16, 1e-3), wp, mp, cp, log10=False), p[0], atol=1e-14)
    # Pfa 1: threshold 0; beyond the last float below 1: 1 (only D = 1 passes, Pfa 0)
    assert sp_threshold(1.0, w)[0] == 0.0 and sp_threshold(-1e4, w)[0] == 1.0
    # below the Gaussian threshold for the same Pfa (the lighter tail)
    sigma = float(detection_sigma(w, None, C))
    g = float(threshold_for_pfa(1e-9, sigma, float(h0_v_moments(C)[0])))
    assert sp_threshold(1e-9, w)[0] < g - 0.01


def test_saddlepoint_rate_with_the_real_quantizer():
    """End to end: 200,000 random watermarks against fixed coefficients (all in S_F
    whatever w, so one threshold), D_L by the batch kernel; the share above the
    saddlepoint threshold for Pfa p is p (10% at 1e-2, 30% at 1e-3: 4.5 and 4 s.e.)."""
    rng = np.random.default_rng(42)
    mag = T_MIN / (1 - C) * 10 ** rng.uniform(0.01, 3, (K, N_COEF))
    u = np.where(USED, mag * rng.choice([-1.0, 1.0], mag.shape), 0.0)
    rw = random_watermarks(jax.random.key(3), 200_000, K, N_MAX)
    d_low, _ = batch_detection_ratio(u, rw, C, T_MIN, 5, 12)
    d_low = np.asarray(d_low)
    low, _ = band_masks(N_MAX, 5, 12)
    a = np.abs(u)[:, low].ravel()
    assert a.size <= N_PAD
    thr = sp_threshold([1e-2, 1e-3], a)
    rate = np.array([(d_low >= t).mean() for t in thr])
    assert abs(rate[0] / 1e-2 - 1) < 0.10 and abs(rate[1] / 1e-3 - 1) < 0.30, rate


def test_statistics_facade_re_exports_the_modules():
    from jaxmark.scheme import statistics

    assert statistics.detection_ratio is detection_ratio
    assert statistics.batch_detection_ratio is batch_detection_ratio
    assert statistics.threshold_for_pfa_saddlepoint is threshold_for_pfa_saddlepoint
    assert all(hasattr(statistics, name) for name in statistics.__all__)
