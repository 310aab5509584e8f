"""Adversarial attacks on the marked procedural mesh: budgets hold, the real detector
is defeated where the model says so."""

import numpy as np
import pytest

from jaxmark import Params
from jaxmark.tune import adversarial as adv

PARAMS = Params(n_patches=3, n_high=8)  # the same as conftest.py's
KEY = "tune test key"


@pytest.fixture(scope="module")
def setup(marked):
    return adv._Setup(marked, PARAMS)


def test_white_box_defeats_the_detector_within_budget(marked, setup):
    res = adv.white_box(marked, KEY, PARAMS, budget=3e-5, steps=20, progress_bar=False,
                        measure=10_000, _setup=setup)  # fmt: skip
    assert res.proxy <= 3e-5 * (1 + 1e-9)
    assert res.defeated
    assert res.model_value < 0  # the model agrees
    assert res.detection.d_low == pytest.approx(res.model_value + res.detection.threshold_low,
                                                abs=0.03)  # fmt: skip
    assert 0.7 * res.proxy < res.mrms < 1.3 * res.proxy  # the proxy is the MRMS
    np.testing.assert_array_equal(res.mesh.faces, marked.faces)


def test_hausdorff_budget_bounds_every_vertex(marked, setup):
    res = adv.white_box(marked, KEY, PARAMS, budget=2e-5, norm="hausdorff", steps=20,
                        progress_bar=False, measure=0, _setup=setup)  # fmt: skip
    moved = np.linalg.norm(res.mesh.vertices - marked.vertices, axis=1)
    assert moved.max() <= 2e-5 * setup.diag * (1 + 1e-9)
    assert res.mrms is None


def test_no_key_attack_needs_more_but_works(marked, setup):
    res = adv.no_key(marked, PARAMS, budget=1e-4, n_keys=3, steps=20, check_key=KEY,
                     progress_bar=False, measure=0, _setup=setup)  # fmt: skip
    assert res.defeated
    assert res.model_value < 0.9


def test_noise_threshold_brackets(marked):
    out = adv.noise_threshold(marked, KEY, PARAMS, lo=0.05, hi=1.0, rounds=2, measure=10_000)
    assert out["percent"] is not None and 0.05 < out["percent"] <= 1.0
    assert out["mrms"] > 0
    assert all(t[2] for t in out["trace"] if t[0] >= out["percent"])
