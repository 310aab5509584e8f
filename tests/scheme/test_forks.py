"""Layout forks (``Params(layout_forks=F)``): the detector also tries the layout's
marginal decisions the other way and states the best layout's Pfa times the layouts."""

import math

import numpy as np
import pytest

import jaxmark
from jaxmark.attacks import uniform_noise
from jaxmark.evaluate.methods import SpheroidalMethod
from jaxmark.scheme.keys import key_streams
from jaxmark.scheme.surface import SurfaceAnalyzer, fork_analyses
from jaxmark.scheme.surface.forks import (
    fold_margin,
    layout_signature,
    marginal,
    separation_margin,
)
from jaxmark.scheme.watermark import detection_from_coeffs, forked_detection

PARAMS = jaxmark.Params(analysis="surface", n_patches=4, n_high=8)


@pytest.fixture(scope="module")
def marked():
    v, f = jaxmark.bumpy_blob(subdivisions=4)
    mesh = jaxmark.Mesh(vertices=v, faces=f)
    return jaxmark.embed(mesh, "fork key", PARAMS)


@pytest.fixture(scope="module")
def noisy(marked):
    v, f = uniform_noise(np.asarray(marked.vertices), marked.faces, percent=0.3, seed=2)
    return jaxmark.Mesh(vertices=v, faces=f)


def test_params_check_layout_forks():
    with pytest.raises(ValueError, match="layout_forks"):
        jaxmark.Params(analysis="surface", layout_forks=-1)
    with pytest.raises(ValueError, match="analysis='surface'"):
        jaxmark.Params(layout_forks=2)
    assert jaxmark.Params(analysis="surface", layout_forks=3).layout_forks == 3


def test_margins_and_the_marginal_decisions():
    assert fold_margin(0.0, 0.01) == math.inf
    assert fold_margin(0.02, 0.01) == pytest.approx(1.0)  # one band (a factor 2) above
    assert fold_margin(0.005, 0.01) == pytest.approx(1.0)
    assert separation_margin(1.05) == pytest.approx(1.0)
    decisions = [(0, 0, False, 3.0), (0, 1, True, 0.5), (1, 0, False, 0.2),
                 (2, 0, False, 0.5), (3, 1, True, 0.9)]  # fmt: skip
    assert marginal(decisions, 3) == [(1, 0), (0, 1), (2, 0)]  # nearest first, ties in order
    assert marginal(decisions, 10) == [(1, 0), (0, 1), (2, 0), (3, 1)]  # margins below 1 only
    assert marginal(decisions, 0) == []


def test_a_flip_turns_one_decision_and_the_cache_changes_nothing(marked):
    an = SurfaceAnalyzer(marked.n_vertices, marked.faces, PARAMS)
    x = np.array(marked.vertices[an.vertices])
    st = key_streams("fork key")
    plain = an.analyze(x, st, require_all=False, with_maps=False)
    decisions, cache = [], {}
    logged = an.analyze(x, st, require_all=False, with_maps=False, decisions=decisions,
                        cache=cache)  # fmt: skip
    assert np.array_equal(plain.coeffs, logged.coeffs)  # bit for bit
    assert layout_signature(plain) == layout_signature(logged)
    accepted = [(j, k) for j, k, ok, _ in decisions if ok]
    assert len(accepted) == len(plain.patch_ids)
    j, k = accepted[0]
    turned = an.analyze(x, st, require_all=False, with_maps=False, flips=frozenset([(j, k)]),
                        cache=cache)  # fmt: skip
    r = dict(zip(plain.patch_ids.tolist(), plain.radii.tolist(), strict=True))[j]
    assert (j, r) not in set(zip(turned.patch_ids.tolist(), turned.radii.tolist(), strict=True))
    again = an.analyze(x, st, require_all=False, with_maps=False, flips=frozenset([(j, k)]))
    assert np.array_equal(again.coeffs, turned.coeffs)  # the shared cache changes nothing


def test_forked_detection_states_the_best_layout_times_the_layouts(noisy):
    p = PARAMS.replace(layout_forks=4)
    an = SurfaceAnalyzer(noisy.n_vertices, noisy.faces, p)
    st = key_streams("fork key")
    analyses = fork_analyses(an, np.array(noisy.vertices[an.vertices]), st, p)
    assert 1 <= len(analyses) <= 5
    assert len({layout_signature(a) for a in analyses}) == len(analyses)
    raw = [detection_from_coeffs(a.coeffs, a.patch_ids, st, p) for a in analyses]
    det = jaxmark.detect(noisy, "fork key", p)
    assert det.n_layouts == len(analyses)
    assert det.d_low == max(r.d_low for r in raw)
    best = max(raw, key=lambda r: r.d_low)
    lm = math.log10(len(analyses))
    assert det.log10_pfa_low == pytest.approx(min(0.0, best.log10_pfa_low + lm), abs=1e-9)
    plain = jaxmark.detect(noisy, "fork key", PARAMS)
    assert det.d_low >= plain.d_low and plain.n_layouts == 1
    assert det.d_low == forked_detection(analyses, st, p).d_low


def test_forks_keep_wrong_keys_unmarked(marked):
    p = PARAMS.replace(layout_forks=4)
    assert jaxmark.detect(marked, "fork key", p).watermarked
    for k in range(3):
        det = jaxmark.detect(marked, f"another key {k}", p)
        assert not det.watermarked and det.d_low < 0.75


def test_h0_sequences_of_one_layout_score_as_without_forks(marked):
    """The forked batch H0 over a single layout is the plain one, bit for bit."""
    p = PARAMS
    method = SpheroidalMethod(p)
    prepared = method.prepare(np.asarray(marked.vertices), marked.faces)
    out = method.detect(prepared, key_streams("fork key"))
    d, lp, _ = method.score(out, 64, 5)
    d2, lp2, extra = method._score_forks([out.evidence], 64, 5)
    assert np.array_equal(d, d2) and np.array_equal(lp, lp2)
    assert extra["n_layouts"] == 1
