"""The strength tuner: its model agrees with the detector, steps are reproducible and
stay within the budget, and the result reaches embed/detect and JSON."""

import importlib
import json
import pkgutil

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxmark.scheme
from jaxmark import Mesh, Params, detect, embed
from jaxmark.scheme import embedder
from jaxmark.scheme.embedder import ratios, strengths
from jaxmark.tune import StrengthTuner, TunedStrengths, build_problem, tune
from jaxmark.tune.model import detection_model, embedded_model
from jaxmark.tune.strengths import adam, expected_proxy

PARAMS = Params(n_patches=3, n_high=8)  # the same as conftest.py's
KEY = "tune test key"

ATTACKS = ("E_taubin_2",)  # one attack keeps the compile short (the CLI test uses it too)


@pytest.fixture(scope="module")
def problem(blob):
    return build_problem(blob, KEY, PARAMS, attacks=ATTACKS)


def test_model_detection_equals_the_detector(problem):
    kp = problem.keys[0]
    c = jnp.asarray(strengths(PARAMS))
    wu, moved, j0 = embedded_model(kp, c, problem.consts)
    # The embedded coefficients are lattice points: D_L = 1.
    clean = ratios(np.asarray(wu), np.asarray(kp.w), PARAMS)
    assert float(clean.d_low) == pytest.approx(1.0, abs=1e-12)
    rng = np.random.default_rng(0)
    for scale in (0.002, 0.02):  # inside the cells, and wrapped into other cells
        u_att = wu * (1 + scale * rng.normal(size=wu.shape))
        got = detection_model(u_att, wu, moved, j0, c, kp.w, problem.consts)
        ref = ratios(np.asarray(u_att), np.asarray(kp.w), PARAMS)
        assert float(got.d_low) == pytest.approx(float(ref.d_low), abs=1e-10)


def test_model_gradient_against_finite_differences(problem):
    kp = problem.keys[0]
    c0 = jnp.asarray(strengths(PARAMS))
    wu, moved, j0 = embedded_model(kp, c0, problem.consts)
    u_att = wu * (1 + 0.003 * np.random.default_rng(1).normal(size=wu.shape))
    deg = np.asarray(problem.degree)

    def f(cd):  # cells held (j0, j1, xi fixed): the derivative the tuner follows
        c = cd[deg]
        wu_c = kp.u0 + c * (wu - kp.u0) / c0
        # The threshold is held fixed in the gradient: check the part that moves.
        return detection_model(u_att, wu_c, moved, j0, c, kp.w, problem.consts).d_low

    cd = jnp.full(PARAMS.n_high + 1, 0.01)
    g = np.asarray(jax.grad(f)(cd))
    h = 1e-9
    for n in range(1, PARAMS.n_low + 1):
        e = jnp.zeros_like(cd).at[n].set(h)
        fd = (float(f(cd + e)) - float(f(cd - e))) / (2 * h)
        assert fd == pytest.approx(g[n], rel=1e-4, abs=1e-8)


def test_expected_proxy_is_quadratic_and_close_to_realized(problem):
    c = np.full(PARAMS.n_high + 1, 0.01)
    p1 = expected_proxy(problem, c)
    assert expected_proxy(problem, 2 * c) == pytest.approx(2 * p1, rel=1e-12)
    assert problem.uniform_proxy() == pytest.approx(p1, rel=1e-12)
    tuner = StrengthTuner(problem, adam(0.1))
    _, realized = tuner.evaluate(tuner.init(0).theta)
    assert 0.5 * p1 < realized < 2.0 * p1


def test_tuner_steps_reproducible_within_budget(problem):
    tuner = StrengthTuner(problem, adam(0.1), n_samples=1)

    def run():
        state = tuner.init(seed=3)
        infos = []
        for _ in range(4):
            state, info = tuner.update(state)
            infos.append(info)
        return state, infos

    s1, i1 = run()
    s2, i2 = run()
    np.testing.assert_array_equal(np.asarray(s1.theta), np.asarray(s2.theta))
    for info in i1:
        assert float(info.expected_proxy) <= tuner.budget * (1 + 1e-9)
        c = np.asarray(info.strengths)
        assert np.all((c[1:] >= tuner.c_min) & (c[1:] <= tuner.c_max))
        np.testing.assert_allclose(c[PARAMS.n_low + 1 :], PARAMS.c_high)
    assert not np.allclose(np.asarray(s1.theta), np.asarray(tuner.init(3).theta))


def test_tune_returns_a_usable_result(problem, blob, tmp_path):
    tuned = tune(blob, KEY, PARAMS, problem=problem, steps=10, learning_rate=0.1,
                 progress_bar=False, seed=0)  # fmt: skip
    info = tuned.info
    assert len(info["history"]["objective"]) == 10
    # On the same draws, the Taubin margin improves.
    assert info["final_margins"][0] > info["start_margins"][0]
    # Scaled to the realized budget: that of the uniform start.
    assert tuned.budget == pytest.approx(info["realized_proxy_start"], rel=1e-12)
    assert 0.85 * tuned.budget < info["realized_proxy"] <= tuned.budget * (1 + 1e-9)
    path = tuned.save(tmp_path / "tuned.json")
    back = TunedStrengths.load(path)
    assert back == tuned
    assert json.loads(path.read_text())["format"] == "jaxmark.tune.strengths/1"
    # The saved base parameters come back with the tuned strengths in them.
    params = back.params()
    assert params == PARAMS.replace(strengths_by_degree=tuned.strengths_by_degree)
    assert hash(params) == hash(back.params())
    vec = back.strengths()
    assert vec.shape == ((PARAMS.n_high + 1) ** 2,)
    # The strengths reach the embedder and the detector through the params alone.
    v, f = blob
    np.testing.assert_array_equal(embedder.strengths(params), vec)
    marked, trace = embed(Mesh(vertices=v, faces=f), KEY, params, return_trace=True)
    det = detect(marked, KEY, params)
    assert det.watermarked and det.d_low > 0.99
    # The embedder's last blind re-analysis is the detector's: the same statistic.
    assert det.d_low == pytest.approx(trace.d_low[-1], abs=1e-12)
    # Detected with the wrong (uniform) strengths, the lattice no longer fits.
    assert detect(marked, KEY, PARAMS).d_low < det.d_low - 0.1
    # The uniform parameters are untouched by the tuned ones.
    np.testing.assert_array_equal(embedder.strengths(PARAMS), np.where(vec > 0, 0.01, 0))


def _scheme_strength_functions():
    """Every ``strengths`` function that a module of jaxmark.scheme holds (the embedder's
    and each module that imported it by name, such as the detector's)."""
    found = {}
    for info in pkgutil.iter_modules(jaxmark.scheme.__path__):
        mod = importlib.import_module(f"jaxmark.scheme.{info.name}")
        fn = getattr(mod, "strengths", None)
        if callable(fn):
            found[info.name] = fn
    return found


def test_embedding_and_detection_use_the_same_tuned_strengths():
    """Guards issue 14's first bug. ``TunedStrengths.applied()`` monkeypatched
    ``jaxmark.scheme.embedder.strengths``, but the detector (``watermark.py``) had
    imported that function by name: inside the block the embedding read the tuned c_n
    and the detection's threshold the uniform ones. The bridge is gone; the strengths
    travel in ``Params.strengths_by_degree``, so every copy of the name in the scheme
    gives the same array for the tuned params: the tuned one."""
    c = (0.01,) + tuple(0.004 + 0.002 * n for n in range(1, 6)) + (0.01,) * 3
    tuned = TunedStrengths(c, n_low=5, n_high=8)
    params = tuned.params(PARAMS)
    assert params.strengths_by_degree == c
    fns = _scheme_strength_functions()
    assert fns, "no strengths function found in jaxmark.scheme"
    for name, fn in fns.items():
        np.testing.assert_array_equal(fn(params), tuned.strengths(), err_msg=name)
    # and no patching: the uniform params keep the uniform strengths everywhere
    for name, fn in fns.items():
        np.testing.assert_array_equal(fn(PARAMS), strengths(PARAMS), err_msg=name)
    assert not hasattr(tuned, "applied")


def test_band_granularity_gives_todays_params(blob):
    t = TunedStrengths((0.02,) * 6 + (0.01,) * 3, n_low=5, n_high=8, granularity="band")
    p = t.params(PARAMS)
    assert (p.strength, p.c_high) == (0.02, 0.01)
    np.testing.assert_array_equal(strengths(p), t.strengths())
    with pytest.raises(ValueError, match="N_L"):
        t.params(PARAMS.replace(n_high=9))
    with pytest.raises(ValueError, match="strengths"):
        TunedStrengths((0.01,) * 3, n_low=5, n_high=8)
    with pytest.raises(ValueError, match="format"):
        TunedStrengths.from_json('{"format": "other"}')
