"""Tests of jaxmark.scheme.statistics against numpy references (paper eqs 55-71, App. A, C)."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.optimize
import scipy.special
import scipy.stats

import jaxmark  # noqa: F401  (float64)
from jaxmark.scheme import keys, lattice, statistics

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
    _, _, v, inl = map(np.asarray, statistics.quantization_residuals(u, w, c, T_MIN))
    assert inl.sum() > 200
    assert np.all(v[inl] > 0) and np.all(v[inl] <= 1)
    assert np.all(np.isnan(v[~inl]))
    assert v[inl].min() < 0.02 and v[inl].max() > 0.98  # the whole range is visited
    # on freshly embedded coefficients: z = 0 and v = 1 exactly
    wu, moved = lattice.embed_coefficients(u, w, c, T_MIN, mask=USED)
    qu, z, v1, inl1 = map(np.asarray, statistics.quantization_residuals(wu, w, c, T_MIN))
    sel = inl1 & USED
    np.testing.assert_array_equal(sel, np.asarray(moved))
    np.testing.assert_array_equal(v1[sel], 1.0)
    np.testing.assert_array_equal(z[sel], 0.0)


def test_d_is_one_without_attack_eq70():
    rng = np.random.default_rng(1)
    u = realistic_coeffs(rng)
    w = keys.watermark_sequence(keys.key_streams("eq70"), K, N_MAX)
    wu, _ = lattice.embed_coefficients(u, w, C, T_MIN, mask=USED)
    st = statistics.detection_ratio(wu, w, C, T_MIN, 5, 12)
    assert float(st.d_low) == 1.0 and float(st.d_high) == 1.0
    # the Gaussian H0 model then gives Pfa = Phi(-(1/2) / sigma)
    for lp, sig in (
        (st.log10_pfa_low, st.sigma_low),
        (st.log10_pfa_high, st.sigma_high),
    ):
        np.testing.assert_allclose(lp, scipy.special.log_ndtr(-0.5 / float(sig)) / LN10, rtol=1e-12)
        assert float(lp) < -10
    # the wrong key: D back near 1/2
    w2 = keys.watermark_sequence(keys.key_streams("another key"), K, N_MAX)
    st2 = statistics.detection_ratio(wu, w2, C, T_MIN, 5, 12)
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
    st = statistics.detection_ratio(u, w, c, T_MIN, n_low, n_high)
    ref = ref_detection(np.asarray(u), w, c, T_MIN, n_low, n_high)
    for band in ("low", "high"):
        d, count, sigma = ref[band]
        np.testing.assert_allclose(getattr(st, f"d_{band}"), d, rtol=1e-12)
        assert int(getattr(st, f"n_{band}_used")) == count
        if count == 0:  # (1, 1): L_H is empty
            assert float(getattr(st, f"log10_pfa_{band}")) == 0.0
            continue
        np.testing.assert_allclose(getattr(st, f"sigma_{band}"), sigma, rtol=1e-12)
        np.testing.assert_allclose(
            getattr(st, f"log10_pfa_{band}"),
            scipy.special.log_ndtr(-(d - 0.5) / sigma) / LN10,
            rtol=1e-10,
        )
        assert 0 < d <= 1  # eq. 63
    if seed == 1:
        assert 0.55 < float(st.d_low) < 0.999


def test_s_f_uses_the_lattice_condition_not_the_unscaled_magnitude():
    # |u| >= t_min but |u (1 - c w)| < t_min: not in S_F (qu = u', z = 0 would fake v = 1)
    u = np.zeros((1, 4))
    u[0, 1] = T_MIN * 1.001  # (n, m) = (1, -1)
    w = np.zeros((1, 4))
    w[0, 1] = 1.0  # s = 1 - c < 1
    st = statistics.detection_ratio(u, w, 0.01, T_MIN, 1, 1)
    assert int(st.n_low_used) == 0
    w[0, 1] = -1.0
    st = statistics.detection_ratio(u, w, 0.01, T_MIN, 1, 1)
    assert int(st.n_low_used) == 1


def test_empty_band_convention():
    u = np.full((K, N_COEF), 1e-4)  # all below t_min
    w = random_w(np.random.default_rng(3), u.shape)
    st = statistics.detection_ratio(u, w, C, T_MIN, 5, 12)
    assert np.isnan(float(st.d_low)) and np.isnan(float(st.d_high))
    assert float(st.pfa_low) == 1.0 and float(st.log10_pfa_high) == 0.0
    assert int(st.n_low_used) == 0 and int(st.n_high_used) == 0
    assert np.isnan(float(st.sigma_low))


def test_detection_input_validation():
    u = np.zeros((K, N_COEF))
    with pytest.raises(ValueError):
        statistics.detection_ratio(u, u, C, T_MIN, 0, 12)
    with pytest.raises(ValueError):
        statistics.detection_ratio(u, u, C, T_MIN, 5, 13)
    with pytest.raises(ValueError):
        statistics.detection_ratio(u[:, :-1], u[:, :-1], C, T_MIN, 5, 12)


# ---------------------------------------------------------------------------
# H0: Appendix C
# ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def h0_sample():
    """20,000 detections of random keys against one fixed random object."""
    rng = np.random.default_rng(42)
    u = realistic_coeffs(rng)
    w = np.where(USED, rng.uniform(-1, 1, (20_000, K, N_COEF)), 0.0)
    det = jax.jit(jax.vmap(lambda ww: statistics.detection_ratio(u, ww, C, T_MIN, 5, 12)))
    return u, det(w)


def test_h0_mean_and_std_of_d(h0_sample):
    u, st = h0_sample
    n = st.d_low.shape[0]
    mean_v, var_v = map(float, statistics.h0_v_moments(C))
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
    rw = statistics.random_watermarks(jax.random.key(11), B, K, N_MAX)
    dl, dh = map(np.asarray, statistics.batch_detection_ratio(u, rw, C, T_MIN, 5, 12))
    st = statistics.detection_ratio(u, rw.materialize(0, 1)[0], C, T_MIN, 5, 12)
    for d, sigma in ((dl, st.sigma_low), (dh, st.sigma_high)):
        for pfa in (1e-2, 1e-3):
            thr = float(statistics.threshold_for_pfa(pfa, sigma))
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
    np.testing.assert_allclose(statistics.false_alarm_probability(d, sigma), want, rtol=1e-12)
    np.testing.assert_allclose(
        statistics.log10_false_alarm_probability(d, sigma), np.log10(want), rtol=1e-13, atol=1e-15
    )
    zt = np.array([40.0, 100.0, 1e3, 1e5])
    lt = np.asarray(statistics.log10_false_alarm_probability(0.5 + zt * sigma, sigma))
    assert np.all(np.isfinite(lt))
    np.testing.assert_allclose(lt, scipy.special.log_ndtr(-zt) / LN10, rtol=1e-13)
    # jaxmark's log_ndtr against scipy over the whole tail, joins included
    x = -np.concatenate([np.linspace(0, 60, 6001), np.geomspace(60, 1e150, 300)])
    np.testing.assert_allclose(statistics.log_ndtr(x), scipy.special.log_ndtr(x), rtol=2e-15)
    asym = (-(zt**2) / 2 - np.log(zt) - 0.5 * np.log(2 * np.pi)) / LN10  # Mills ratio
    np.testing.assert_allclose(lt[1:], asym[1:], rtol=1e-4)
    assert lt[-1] < -2e9


def test_threshold_for_pfa_round_trip():
    sigma = np.array([0.02, 0.05])
    for pfa in (0.3, 1e-2, 1e-3, 1e-10, 1e-100, 1e-300):
        t = np.asarray(statistics.threshold_for_pfa(pfa, sigma))
        np.testing.assert_allclose(t, 0.5 - sigma * scipy.special.ndtri(pfa), rtol=1e-13)
        np.testing.assert_allclose(
            statistics.log10_false_alarm_probability(t, sigma), math.log10(pfa), rtol=1e-9
        )
    for lp in (-0.5, -2.0, -50.0, -299.0, -301.0, -400.0, -5000.0, -1e6):
        t = np.asarray(statistics.threshold_for_log10_pfa(lp, sigma))
        assert np.all(np.isfinite(t)) and np.all(t >= 0.5)
        np.testing.assert_allclose(
            statistics.log10_false_alarm_probability(t, sigma), lp, rtol=1e-11
        )
    # both routes agree where both work
    np.testing.assert_allclose(
        statistics.threshold_for_log10_pfa(-3.0, 0.03),
        statistics.threshold_for_pfa(1e-3, 0.03),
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
        x = float(statistics._inverse_log_ndtr(target_log10 * LN10))
        mu1 = 0.5 - 2 * sd * x
        d1 = _sample_with(mu1, sd, 500, rng)
        res = statistics.gaussian_eer(d0, d1)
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
    res = statistics.gaussian_eer(d0, d1)
    t = float(statistics.gaussian_eer_threshold(d0, d1))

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
    res1 = statistics.gaussian_eer(d0, np.ones(10))
    want1 = scipy.special.log_ndtr(-(1 - d0.mean()) / d0.std(ddof=1)) / LN10
    np.testing.assert_allclose(res1.log10_eer, want1, rtol=1e-12)
    assert float(statistics.gaussian_eer(np.ones(4), np.ones(2)).eer) == 0.5
    assert float(statistics.gaussian_eer(np.ones(4), np.full(2, 0.5)).eer) == 1.0
    with pytest.raises(ValueError):
        statistics.gaussian_eer(d0, [1.0])


def test_empirical_roc_against_brute_force():
    rng = np.random.default_rng(12)
    d0 = rng.normal(0.5, 0.05, 300)
    d1 = np.concatenate([rng.normal(0.7, 0.1, 199), [d0[3]]])  # a tie across samples
    roc = statistics.empirical_roc(d0, d1)
    thr, pfa, pfr = map(np.asarray, roc)
    assert thr.shape == (502,) and thr[0] == -np.inf and thr[-1] == np.inf
    assert np.all(np.diff(thr) >= 0)
    np.testing.assert_allclose(pfa, [(d0 >= t).mean() for t in thr], rtol=1e-15, atol=0)
    np.testing.assert_allclose(pfr, [(d1 < t).mean() for t in thr], rtol=1e-15, atol=0)
    assert pfa[0] == 1 and pfr[0] == 0 and pfa[-1] == 0 and pfr[-1] == 1
    eer = float(statistics.empirical_eer(roc))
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
    rw = statistics.random_watermarks(jax.random.key(3), 13, K, N_MAX)
    W = np.asarray(rw.materialize())
    # make a few sequences the embedded one: D = 1 there
    u_marked, _ = lattice.embed_coefficients(u, W[5], c, T_MIN, mask=USED)
    for coeffs in (u, np.asarray(u_marked)):
        loop = [statistics.detection_ratio(coeffs, W[b], c, T_MIN, 5, 12) for b in range(13)]
        want_l = np.array([float(s.d_low) for s in loop])
        want_h = np.array([float(s.d_high) for s in loop])
        for wb in (rw, W):
            dl, dh = statistics.batch_detection_ratio(
                coeffs, wb, c, T_MIN, 5, 12, block_size=block_size
            )
            assert dl.shape == (13,) and dh.shape == (13,)
            np.testing.assert_allclose(dl, want_l, rtol=0, atol=1e-13)
            np.testing.assert_allclose(dh, want_h, rtol=0, atol=1e-13)
    assert abs(want_l[5] - 1.0) < 1e-13


def test_batch_empty_band_and_validation():
    u = np.full((2, 25), 1e-4)
    rw = statistics.random_watermarks(jax.random.key(0), 5, 2, 4)
    dl, dh = statistics.batch_detection_ratio(u, rw, C, T_MIN, 2, 4)
    assert np.all(np.isnan(dl)) and np.all(np.isnan(dh))
    with pytest.raises(ValueError):
        statistics.batch_detection_ratio(np.zeros((3, 25)), rw, C, T_MIN, 2, 4)
    with pytest.raises(ValueError):
        statistics.batch_detection_ratio(u, np.zeros((5, 2, 16)), C, T_MIN, 2, 4)


def test_random_watermarks_layout_and_consistency():
    key = jax.random.key(123)
    rw = statistics.random_watermarks(key, 50, K, N_MAX)
    assert rw.shape == (50, K, N_COEF) and len(rw) == 50
    assert "seed=<hidden>" in repr(rw)
    W = np.asarray(rw.materialize())
    assert W.shape == (50, K, N_COEF) and W.dtype == np.float64
    assert np.all(W[:, :, ~USED] == 0)
    assert np.all((W[:, :, USED] >= -1) & (W[:, :, USED] < 1))
    # entries depend on (seed, b, i, p) only
    np.testing.assert_array_equal(
        statistics.random_watermarks(key, 7, K, N_MAX).materialize(), W[:7]
    )
    np.testing.assert_array_equal(rw.materialize(20, 30), W[20:30])
    small = np.asarray(statistics.random_watermarks(key, 50, 2, 4).materialize())
    np.testing.assert_array_equal(small, W[:, :2, :25] * keys.watermark_mask(4))
    other = np.asarray(
        statistics.random_watermarks(jax.random.key(124), 50, K, N_MAX).materialize()
    )
    assert np.mean(other[:, :, USED] == W[:, :, USED]) == 0


def test_random_watermarks_are_uniform_and_uncorrelated():
    rw = statistics.random_watermarks(jax.random.key(5), 4000, K, N_MAX)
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
        statistics.random_watermarks(jax.random.key(0), 0, K, N_MAX)
    with pytest.raises(ValueError):
        statistics.random_watermarks(jax.random.key(0), 10, K, 300)
    with pytest.raises(TypeError):
        statistics.random_watermarks(jax.random.key(0), 10.0, K, N_MAX)
    # a secret is accepted like in key_streams
    a = statistics.random_watermarks("secret", 3, 1, 2).materialize()
    b = statistics.random_watermarks(keys.derive_key("secret"), 3, 1, 2).materialize()
    np.testing.assert_array_equal(a, b)


def test_jittable_and_vmappable():
    rng = np.random.default_rng(30)
    u = realistic_coeffs(rng)
    w = random_w(rng, (3, K, N_COEF))
    f = jax.jit(jax.vmap(lambda ww: statistics.detection_ratio(u, ww, C, T_MIN, 5, 12).d_low))
    got = np.asarray(f(w))
    want = [float(statistics.detection_ratio(u, w[b], C, T_MIN, 5, 12).d_low) for b in range(3)]
    np.testing.assert_allclose(got, want, rtol=1e-14)
    assert jnp.asarray(got).dtype == jnp.float64
