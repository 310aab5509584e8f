"""The lattice ceiling (``Params.lattice_ceiling``): cells that stop growing above U1,
D_L's votes weighed by min(|u'|, U1), the batch H0 kernel with those weights, and an
embedding with the ceiling found by its own detector."""

import jax
import numpy as np
import pytest

import jaxmark
from jaxmark.scheme import companding as cp
from jaxmark.scheme.bands import band_masks
from jaxmark.scheme.batch_detection import batch_detection_ratio
from jaxmark.scheme.detection_ratio import detection_ratio, quantization_residuals
from jaxmark.scheme.embedder import ratios, strengths
from jaxmark.scheme.h0_sequences import random_watermarks
from jaxmark.scheme.keys import watermark_mask
from jaxmark.scheme.tail import h0_v_moments, threshold_for_pfa_saddlepoint

U1, C = 0.01, 0.02


def _layout(seed, n_high=12, k=5):
    """Coefficients from 1e-5 to 0.1 in the watermarked slots, and a watermark."""
    used = watermark_mask(n_high)
    rng = np.random.default_rng(seed)
    u = np.zeros((k, len(used)))
    u[:, used] = 10.0 ** rng.uniform(-5, -1, (k, used.sum())) * rng.choice([-1, 1], (k, used.sum()))
    return u, rng.uniform(-1, 1, u.shape)


def test_ceiling_is_the_identity_below_u1_and_log_linear_above():
    u = np.concatenate([np.geomspace(1e-8, U1, 50), np.linspace(U1, 80 * U1, 50)])
    u = np.concatenate([u, -u, [0.0]])
    h = np.asarray(cp.compand_ceiling(u, U1))
    below = np.abs(u) <= U1
    np.testing.assert_array_equal(h[below], u[below])
    a = np.abs(u[~below])
    np.testing.assert_allclose(np.log(np.abs(h[~below])), np.log(U1) + a / U1 - 1, rtol=1e-13)
    np.testing.assert_allclose(np.asarray(cp.expand_ceiling(h, U1)), u, rtol=1e-12, atol=0)
    assert np.all(np.sign(h) == np.sign(u)) and float(h[-1]) == 0.0
    # A cell of width L in log|h| is U1 L wide in u above U1, relative L |u| below.
    L = np.log1p(C) - np.log1p(-C)
    big = np.array([2.0, 10.0, 50.0]) * U1
    step = np.asarray(cp.expand_ceiling(cp.compand_ceiling(big, U1) * np.exp(L), U1)) - big
    np.testing.assert_allclose(step, U1 * L, rtol=1e-10)


def test_weight_cap_changes_only_the_weights():
    """detection_ratio with weight_cap: D = 1 - sum g (1 - v) / sum g, g = min(|u'|, cap),
    from the same quantization residuals; cap = inf is the paper's D to the bit."""
    u, w = _layout(1)
    c = np.full(u.shape[1], C)
    s_inf = detection_ratio(u, w, c, 1e-3, 5, 12)
    s_def = detection_ratio(u, w, c, 1e-3, 5, 12, weight_cap=np.inf)
    assert float(s_inf.d_low) == float(s_def.d_low)
    assert float(s_inf.log10_pfa_low) == float(s_def.log10_pfa_low)
    _, _, v, m = (np.asarray(x) for x in quantization_residuals(u, w, c, 1e-3))
    low = band_masks(12, 5, 12)[0]
    sel = m & low[None, :]
    g = np.minimum(np.abs(u), U1)[sel]
    want = 1.0 - np.sum(g * (1.0 - v[sel])) / np.sum(g)
    got = detection_ratio(u, w, c, 1e-3, 5, 12, weight_cap=U1)
    assert float(got.d_low) == pytest.approx(want, abs=1e-13)
    assert float(got.d_low) != pytest.approx(float(s_inf.d_low), abs=1e-6)


@pytest.mark.parametrize("cap", [np.inf, U1])
def test_batch_kernel_takes_the_capped_weights(cap):
    u, _ = _layout(2, k=4)
    c = np.full(u.shape[1], C)
    rw = random_watermarks(jax.random.key(5), 9, 4, 12)
    W = np.asarray(rw.materialize())
    want = [float(detection_ratio(u, W[b], c, 1e-3, 5, 12, weight_cap=cap).d_low) for b in range(9)]
    for wb in (rw, W):
        dl, _ = batch_detection_ratio(u, wb, c, 1e-3, 5, 12, weight_cap=cap)
        np.testing.assert_allclose(np.asarray(dl), want, rtol=0, atol=1e-13)


def test_embed_rule_lands_on_the_companded_lattice_and_moves_big_coefficients_less():
    p = jaxmark.Params(lattice_ceiling=U1, strength=C)
    u, w = _layout(3)
    t, moved = (np.asarray(a) for a in cp.embed_rule(u, w, strengths(p), p))
    assert float(ratios(t, w, p).d_low) == pytest.approx(1.0, abs=1e-12)
    low = band_masks(12, 5, 12)[0]
    big = (np.abs(u) > 2 * U1) & low[None, :] & moved
    assert big.sum() > 10
    L = np.log1p(C) - np.log1p(-C)
    # Above U1 a coefficient moves at most half a cell of U1 L (the paper's: c |u|).
    assert np.max(np.abs(t - u)[big]) <= 0.5 * U1 * L * (1 + 1e-9)
    t_paper, _ = cp.embed_rule(u, w, strengths(p), p.replace(lattice_ceiling=0.0))
    assert np.mean(np.abs(t - u)[big]) < 0.5 * np.mean(np.abs(np.asarray(t_paper) - u)[big])
    # Below U1 (and in the high band) it is the paper's rule.
    same = ~big & (np.abs(u) < U1)
    np.testing.assert_allclose(t[same], np.asarray(t_paper)[same], rtol=1e-14)


def test_h0_of_the_capped_detector_is_the_stated_one():
    """Random watermarks against fixed host coefficients: the stated Pfa of 1e-2 (the
    saddlepoint tail with the capped weights) is met within 2x."""
    p = jaxmark.Params(lattice_ceiling=U1, strength=C, n_high=8)
    u, _ = _layout(4, n_high=8, k=7)
    ws = np.random.default_rng(6).uniform(-1, 1, (20000,) + u.shape)
    d = np.asarray(jax.vmap(lambda w: ratios(u, w, p).d_low)(ws))
    low = band_masks(8, 5, 8)[0]
    h = np.asarray(cp.detector_coefficients(u, p))
    a = np.minimum(np.abs(h), U1)
    sel = (np.abs(h) * (1 - C) >= p.t_min) & low[None, :]
    mean = float(h0_v_moments(C)[0])
    assert abs(d.mean() - mean) < 0.01
    thr = float(threshold_for_pfa_saddlepoint(1e-2, a, sel, C))
    assert 0.5e-2 <= float(np.mean(d >= thr)) <= 2e-2


@pytest.mark.parametrize(
    ("change", "name"),
    [
        ({"lattice_ceiling": -1.0}, "lattice_ceiling"),
        ({"lattice_ceiling": 0.01, "lattice_floor": 0.02}, "lattice_ceiling"),
        ({"lattice_ceiling": 0.02, "lattice_floor": 0.02}, "lattice_ceiling"),
        ({"lattice_ceiling": 1e-4}, "lattice_ceiling"),
        ({"lattice_ceiling": 0.01, "compensation": 0.8}, "lattice_ceiling"),
        ({"lattice_ceiling": 0.01, "detector": "weighted"}, "detector"),
    ],
)
def test_bad_ceiling_parameters_are_named(change, name):
    with pytest.raises(ValueError, match=f"parameter {name}="):
        jaxmark.Params(**change)


def test_embedding_with_the_ceiling_costs_less_distortion_and_is_detected():
    """The zoo's 1k-vertex blob, "bench key 8": the paper's lattice moves it by MRMS
    5.7e-4 (two large-relief patches), the ceiling U1 = 0.01 by a quarter of that or
    less; the mark is found, a wrong key is not, and the output is reproducible."""
    from jaxmark import metrics
    from jaxmark.mesh.zoo import zoo_mesh

    v, f = zoo_mesh("coarse")
    mesh = jaxmark.Mesh(vertices=v, faces=f)
    p = jaxmark.Params(analysis="surface", lattice_ceiling=U1)
    marked = jaxmark.embed(mesh, "bench key 8", p)
    det = jaxmark.detect(marked, "bench key 8", p)
    assert det.watermarked and det.d_low >= 0.999
    assert not jaxmark.detect(marked, "another key", p).watermarked
    assert not jaxmark.detect(mesh, "bench key 8", p).watermarked
    assert metrics.mrms(v, f, np.asarray(marked.vertices), f) <= 1.5e-4
    again = jaxmark.embed(mesh, "bench key 8", p)
    np.testing.assert_array_equal(np.asarray(again.vertices), np.asarray(marked.vertices))


def test_floor_and_ceiling_together():
    """With a floor u0 and a ceiling U1 > u0 the cells are the floor's below U1 (the
    floor alone gives the same targets there) and about U1 L wide above it; the targets'
    D_L is 1 and the weights are the floor's |h| capped at h(U1)."""
    u0 = 0.004
    both = jaxmark.Params(lattice_floor=u0, lattice_ceiling=U1, strength=C)
    floor = both.replace(lattice_ceiling=0.0)
    u, w = _layout(7)
    t, moved = (np.asarray(a) for a in cp.embed_rule(u, w, strengths(both), both))
    assert float(ratios(t, w, both).d_low) == pytest.approx(1.0, abs=1e-12)
    tf, _ = (np.asarray(a) for a in cp.embed_rule(u, w, strengths(floor), floor))
    low = band_masks(12, 5, 12)[0]
    small = low[None, :] & moved & (np.abs(u) < 0.5 * U1) & (np.abs(tf) < 0.5 * U1)
    assert small.sum() > 10
    np.testing.assert_allclose(t[small], tf[small], rtol=1e-12, atol=1e-15)
    big = low[None, :] & moved & (np.abs(u) > 3 * U1)
    assert big.sum() > 10
    L = np.log1p(C) - np.log1p(-C)
    assert np.max(np.abs(t - u)[big]) <= 0.5 * U1 * L * 1.05
    assert np.max(np.abs(tf - u)[big]) > U1 * L
    cap = cp.weight_cap(both)
    assert cap == pytest.approx(float(cp.compand(U1, u0, cp.REF_FACTOR * both.t_min)))
    h = np.asarray(cp.detector_coefficients(u, both))
    hf = np.asarray(cp.detector_coefficients(u, floor))
    keep = low[None, :] & (np.abs(hf) <= cap)
    np.testing.assert_allclose(h[keep], hf[keep], rtol=1e-14)
