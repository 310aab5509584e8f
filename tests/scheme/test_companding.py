"""The lattice's floor (jaxmark.scheme.companding) against numpy references, and the
scheme with it end to end."""

import numpy as np
import pytest
from jax.test_util import check_grads

import jaxmark
from jaxmark.scheme import companding as cp
from jaxmark.scheme.bands import band_masks
from jaxmark.scheme.embedder import ratios
from jaxmark.scheme.lattice import embed_coefficients
from jaxmark.scheme.tail import h0_v_moments, threshold_for_pfa_saddlepoint

U0, REF, C = 0.02, 0.002, 0.01


def ref_compand(u, u0, r):
    """h = sign(u) r exp(asinh(|u| / u0)), 0 at 0: the definition taken literally."""
    u = np.asarray(u, float)
    return np.where(u == 0, 0.0, np.sign(u) * r * np.exp(np.arcsinh(np.abs(u) / u0)))


def ref_expand(h, u0, r):
    h = np.asarray(h, float)
    with np.errstate(divide="ignore"):
        return np.where(h == 0, 0.0, np.sign(h) * u0 * np.sinh(np.log(np.abs(h) / r)))


def _values(seed=0, n=4000):
    rng = np.random.default_rng(seed)
    mag = 10.0 ** rng.uniform(-8, 1, n)
    return mag * rng.choice([-1.0, 1.0], n)


def test_compand_and_expand_match_the_reference_and_invert_each_other():
    u = _values()
    h = np.asarray(cp.compand(u, U0, REF))
    np.testing.assert_allclose(h, ref_compand(u, U0, REF), rtol=1e-14)
    # Below the floor h holds u to about 1e-16 u0 absolute (h is near r there).
    back = np.asarray(cp.expand(h, U0, REF))
    np.testing.assert_allclose(back, ref_expand(h, U0, REF), rtol=1e-12, atol=1e-15 * U0)
    np.testing.assert_allclose(back, u, rtol=1e-12, atol=1e-15 * U0)
    # |h| >= r, even in u; exact zeros (the layout's empty slots) stay zero.
    assert np.all(np.abs(h) >= REF) and np.all(np.sign(h) == np.sign(u))
    np.testing.assert_array_equal(np.asarray(cp.compand(-u, U0, REF)), -h)
    assert float(cp.compand(0.0, U0, REF)) == 0.0 and float(cp.expand(0.0, U0, REF)) == 0.0


def test_compand_is_relative_above_the_floor_and_additive_below():
    """log|h| = log r + asinh(|u| / u0): a lattice cell of width L in log|h| is a cell of
    relative width L in u far above u0 and of absolute width u0 L far below it."""
    L = np.log1p(C) - np.log1p(-C)
    big = np.array([50 * U0, 500 * U0])
    lb = np.log(np.asarray(cp.compand(big, U0, REF)))
    lb2 = np.log(np.asarray(cp.compand(big * np.exp(L), U0, REF)))
    np.testing.assert_allclose(lb2 - lb, L, rtol=2e-3)
    small = np.array([1e-6, 1e-4]) * U0
    ls = np.log(np.asarray(cp.compand(small, U0, REF)))
    ls2 = np.log(np.asarray(cp.compand(small + U0 * L, U0, REF)))
    np.testing.assert_allclose(ls2 - ls, L, rtol=1e-3)


def test_compand_gradients():
    """h jumps from -r to r at u = 0 (an empty slot stays empty): points off zero."""
    u = np.array([-0.3, -4e-3, 3e-3, 0.05, 1.7])
    check_grads(lambda x: cp.compand(x, U0, REF), (u,), order=2, modes=["fwd", "rev"], eps=1e-6)
    h = np.asarray(cp.compand(u, U0, REF))
    check_grads(lambda x: cp.expand(x, U0, REF), (h,), order=2, modes=["fwd", "rev"], eps=1e-7)


def _layout(seed, params, k=5):
    """Random coefficients in the package layout: only the watermarked slots nonzero."""
    from jaxmark.scheme.keys import watermark_mask

    used = watermark_mask(params.n_high)
    rng = np.random.default_rng(seed)
    u = np.zeros((k, len(used)))
    u[:, used] = _values(seed, k * used.sum()).reshape(k, -1) * 1e-2
    w = rng.uniform(-1, 1, u.shape)
    return u, w


def test_floor_zero_is_the_papers_lattice_bit_for_bit():
    p = jaxmark.Params()
    u, w = _layout(1, p)
    assert cp.detector_coefficients(u, p) is u
    t0, m0 = embed_coefficients(u, w, C, p.t_min)
    t1, m1 = cp.embed_rule(u, w, C, p)
    np.testing.assert_array_equal(np.asarray(t0), np.asarray(t1))
    np.testing.assert_array_equal(np.asarray(m0), np.asarray(m1))


def test_embedding_lands_every_low_band_coefficient_on_the_lattice():
    """With the floor, every analysed low-band coefficient is moved (none is below
    t_min any more) and the re-analysis of the targets gives D_L = 1; the high band
    is the paper's rule, unchanged."""
    p = jaxmark.Params(lattice_floor=U0)
    u, w = _layout(2, p)
    low, high = band_masks(p.n_high, p.n_low, p.n_high)
    t, moved = (np.asarray(a) for a in cp.embed_rule(u, w, C, p))
    nonzero = u != 0
    assert np.all(moved[:, low] == nonzero[:, low])
    t_paper, _ = embed_coefficients(u, w, C, p.t_min)
    np.testing.assert_array_equal(t[:, ~low], np.asarray(t_paper)[:, ~low])
    st = ratios(t, w, p)
    assert float(st.d_low) == pytest.approx(1.0, abs=1e-12)
    assert int(st.n_low_used) == int(nonzero[:, low].sum())
    # Small coefficients move by up to about half a cell of the floor, u0 L / 2,
    # not by the relative half-cell c |u| of the paper's lattice.
    L = np.log1p(C) - np.log1p(-C)
    small = low[None, :] & nonzero & (np.abs(u) < 1e-3 * U0)
    move = np.abs(t - u)[small]
    assert move.max() <= 0.5 * U0 * L * (1 + 1e-6) + 2 * C * U0
    assert move.max() > 0.25 * U0 * L


def test_targets_below_the_reference_take_the_next_lattice_point():
    """A lattice point with |h| < r is reached by no u; the rule takes the next one."""
    p = jaxmark.Params(lattice_floor=U0)
    low = band_masks(p.n_high, p.n_low, p.n_high)[0]
    u = np.zeros((1, len(low)))
    u[0, low] = np.linspace(1e-9, 2e-4, low.sum())
    hits = 0
    for seed in range(20):
        w = np.random.default_rng(seed).uniform(-1, 1, u.shape)
        t, _ = (np.asarray(a) for a in cp.embed_rule(u, w, C, p))
        h = np.asarray(cp.detector_coefficients(t, p))[0, low]
        assert np.all(np.abs(h) >= cp.REF_FACTOR * p.t_min * (1 - 1e-12))
        assert float(ratios(t, w, p).d_low) == pytest.approx(1.0, abs=1e-12)
        hp, _ = embed_coefficients(np.asarray(cp.detector_coefficients(u, p)), w, C, p.t_min)
        hits += int((np.abs(np.asarray(hp))[0, low] < cp.REF_FACTOR * p.t_min).sum())
    assert hits > 0  # the case was exercised


def test_h0_of_the_companded_detector_is_the_stated_one():
    """Random watermarks against fixed companded host coefficients: the votes follow
    the detector's H0 model, and the stated Pfa 1e-2 is met within 2x."""
    p = jaxmark.Params(lattice_floor=U0, n_high=8)
    u, _ = _layout(3, p, k=7)
    rng = np.random.default_rng(4)
    ws = rng.uniform(-1, 1, (20000,) + u.shape)
    import jax

    d = np.asarray(jax.vmap(lambda w: ratios(u, w, p).d_low)(ws))
    low = band_masks(p.n_high, p.n_low, p.n_high)[0]
    h = np.abs(np.asarray(cp.detector_coefficients(u, p)))
    sel = (h > 0) & low[None, :]
    mean, var = (float(x) for x in h0_v_moments(p.strength))
    wts = h[sel]
    assert d.mean() == pytest.approx(mean, abs=4 * np.sqrt(var * (wts**2).sum()) / wts.sum() / 100)
    thr = float(threshold_for_pfa_saddlepoint(1e-2, h, sel, p.strength))
    assert 0.5e-2 <= float(np.mean(d >= thr)) <= 2e-2


@pytest.mark.parametrize(
    ("change", "name"),
    [
        ({"lattice_floor": -1.0}, "lattice_floor"),
        ({"lattice_floor": float("nan")}, "lattice_floor"),
        ({"lattice_floor": 0.01, "strength": 0.6}, "lattice_floor"),
        ({"lattice_floor": 0.01, "detector": "weighted"}, "detector"),
    ],
)
def test_bad_floor_parameters_are_named(change, name):
    with pytest.raises(ValueError, match=f"parameter {name}="):
        jaxmark.Params(**change)


def test_tuner_refuses_the_floor():
    from jaxmark.tune.analysis import require_smoothed_analysis

    with pytest.raises(ValueError, match="lattice_floor"):
        require_smoothed_analysis(jaxmark.Params(lattice_floor=0.01))


@pytest.mark.parametrize("analysis", ["surface", "smoothed"])
def test_embedding_with_the_floor_is_detected_and_wrong_keys_are_not(analysis):
    """The torus (genus 1) with the surface analysis; the demo's blob with the
    smoothed one (its rays from the centroid place no patch on a torus)."""
    from jaxmark import metrics
    from jaxmark.mesh.zoo import zoo_mesh

    if analysis == "surface":
        v, f = zoo_mesh("torus", n=4000)
    else:
        v, f = jaxmark.bumpy_blob(subdivisions=4)
    p = jaxmark.Params(analysis=analysis, n_patches=4, n_high=8, lattice_floor=U0)
    mesh = jaxmark.Mesh(vertices=v, faces=f)
    marked, trace = jaxmark.embed(mesh, "floor test", p, return_trace=True)
    det = jaxmark.detect(marked, "floor test", p)
    assert det.watermarked and det.d_low >= 0.999
    assert det.n_low > 0
    assert not jaxmark.detect(marked, "another key", p).watermarked
    assert not jaxmark.detect(mesh, "floor test", p).watermarked
    assert metrics.mrms(v, f, np.asarray(marked.vertices), f) <= 5e-4
    again = jaxmark.embed(mesh, "floor test", p)
    np.testing.assert_array_equal(np.asarray(again.vertices), np.asarray(marked.vertices))


@pytest.mark.parametrize("floor", [0.0, U0])
def test_compensation_moves_each_coefficient_alpha_of_the_way(floor):
    """Params.compensation alpha: each moved low-band target lies alpha of the way
    from u to the lattice point in the lattice's log scale (log |h|, h companded
    where there is a floor); the high band's are the lattice points; alpha = 1 is
    the rule without compensation, bit for bit; the targets' D_L is the scalar
    Costa scheme's, 1 - (1 - alpha) / 2 on average."""
    alpha = 0.7
    p1 = jaxmark.Params(lattice_floor=floor)
    p = p1.replace(compensation=alpha)
    u, w = _layout(3, p)
    low, _ = band_masks(p.n_high, p.n_low, p.n_high)
    t1, m1 = (np.asarray(a) for a in cp.embed_rule(u, w, C, p1))
    ta, ma = (np.asarray(a) for a in cp.embed_rule(u, w, C, p))
    np.testing.assert_array_equal(m1, ma)
    np.testing.assert_array_equal(ta[:, ~low], t1[:, ~low])
    h = (lambda x: ref_compand(x, floor, cp.REF_FACTOR * p.t_min)) if floor else (lambda x: x)
    L = np.log1p(C) - np.log1p(-C)
    lu, l1, la = (np.log(np.abs(h(x)), where=ma, out=np.zeros(u.shape)) for x in (u, t1, ta))
    near = ma & low[None, :] & (np.abs(l1 - lu) <= 0.5 * L)  # the nearest point
    bumped = ma & low[None, :] & ~near  # the floor's next point up: reached in full
    assert near.sum() > 0.5 * (ma & low[None, :]).sum()
    np.testing.assert_allclose(la[near] - lu[near], alpha * (l1 - lu)[near], rtol=1e-9, atol=1e-12)
    np.testing.assert_array_equal(ta[bumped], t1[bumped])
    sel = ma & low[None, :]
    assert np.all(np.sign(ta[sel]) == np.sign(u[sel]))
    np.testing.assert_array_equal(ta[~ma], t1[~ma])
    d = float(ratios(ta, w, p).d_low)
    assert abs(d - (1 - (1 - alpha) / 2)) < 0.05
    with pytest.raises(ValueError, match="parameter compensation="):
        jaxmark.Params(compensation=0.0)
    with pytest.raises(ValueError, match="parameter compensation="):
        jaxmark.Params(compensation=1.2)


def test_embedding_with_compensation_is_detected_at_the_targets_statistic():
    """The closed loop stops at the targets' own D_L (about (1 + alpha) / 2), the mark
    is detected, a wrong key is not, and the output is reproducible bit for bit."""
    from jaxmark.mesh.zoo import zoo_mesh

    v, f = zoo_mesh("torus", n=4000)
    p = jaxmark.Params(analysis="surface", n_patches=4, n_high=8, lattice_floor=U0,
                       high_band=False, strength=0.0125, compensation=0.8)  # fmt: skip
    mesh = jaxmark.Mesh(vertices=v, faces=f)
    marked, trace = jaxmark.embed(mesh, "dc test", p, return_trace=True)
    det = jaxmark.detect(marked, "dc test", p)
    assert det.watermarked and 0.85 <= det.d_low <= 0.95
    assert len(trace.d_low) <= 6
    assert not jaxmark.detect(marked, "another key", p).watermarked
    again = jaxmark.embed(mesh, "dc test", p)
    np.testing.assert_array_equal(np.asarray(again.vertices), np.asarray(marked.vertices))
