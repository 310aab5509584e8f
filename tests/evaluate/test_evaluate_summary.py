"""EER / ROC / Pfa wiring of a cell, on synthetic records with known answers."""

import json
import math
import random

import numpy as np
import pytest
import scipy.special
import scipy.stats

import jaxmark  # noqa: F401  (float64)
from jaxmark.evaluate.summary import (
    collect_cells,
    embedding_summary,
    sample_summary,
    summarize,
)
from jaxmark.evaluate.trials import EMBEDDING, embed_role


def gaussian_sample(mean, std, n):
    """n values with exactly this mean and sample std (ddof=1)."""
    z = scipy.stats.norm.ppf((np.arange(n) + 0.5) / n)
    z = (z - z.mean()) / z.std(ddof=1)
    return mean + std * z


@pytest.mark.parametrize("z", [12.4, 18.0, 40.0])
def test_gaussian_eer_in_log_space(z):
    # H0 N(0.5, 0.02), H1 N(m1, 0.005): EER = Phi(-(m1 - m0) / (s0 + s1)) = Phi(-z).
    h0 = gaussian_sample(0.5, 0.02, 400)
    h1 = gaussian_sample(0.5 + z * 0.025, 0.005, 30)
    s = sample_summary(h0, np.full(400, np.nan), h1)
    expected = scipy.special.log_ndtr(-z) / math.log(10)
    assert s["log10_eer"] == pytest.approx(expected, rel=1e-9)
    assert s["log10_eer"] < -30  # 1e-35 and 1e-350 are numbers, not 0
    assert s["eer_threshold"] == pytest.approx(0.5 + 0.02 * z, rel=1e-9)
    assert s["empirical_eer"] == 0.0  # separated samples
    assert s["n"] == 400 and s["n_failed"] == 0


def test_failed_detections_are_misses_in_the_empirical_roc():
    h0 = np.array([0.4, 0.5, 0.6])
    h1 = np.array([0.9, 0.95, np.nan])
    s = sample_summary(h0, np.full(3, np.nan), h1)
    assert s["empirical_eer"] == pytest.approx(1 / 3)
    # the Gaussian fit uses the two finite H1 values
    m1, s1 = 0.925, np.std([0.9, 0.95], ddof=1)
    expected = scipy.special.log_ndtr(-(m1 - 0.5) / (0.1 + s1)) / math.log(10)
    assert s["log10_eer"] == pytest.approx(expected, rel=1e-9)
    # a failed H0 detection is no false alarm: it does not raise the EER
    s2 = sample_summary(np.array([0.4, 0.5, 0.6, np.nan]), np.full(4, np.nan), h1[:2])
    assert s2["empirical_eer"] == 0.0 and s2["n_failed"] == 1


def test_too_few_values_give_no_fit():
    s = sample_summary(np.array([0.5]), np.array([-1.0]), np.array([0.9, 0.95]))
    assert s["log10_eer"] is None and s["empirical_eer"] == 0.0


def test_pfa_calibration_counts_analytic_pfa_below_each_level():
    lp = np.array([-0.5, -1.5, -2.5, -3.5, np.nan])
    s = sample_summary(np.full(5, 0.5), lp, np.array([0.9, 0.91]))
    got = {row["alpha"]: (row["count"], row["measured"]) for row in s["pfa_calibration"]}
    assert got == {0.1: (3, 0.6), 0.01: (2, 0.4), 0.001: (1, 0.2)}


def _records(rng, n_trials=2, drop=None):
    """Cell records shaped like the small run's (3 wrong keys, 200 batch sequences), so
    that the jitted statistics compile once for the whole session."""
    out = []
    for t in range(n_trials):
        base = {"mesh": "m", "attack": "B_noise_0.3", "trial": t}
        out += [
            {**base, "role": "h1", "d_low": 0.9 + 0.01 * t, "log10_pfa_low": -20.0 - t,
             "d_high": 0.8},
            {**base, "role": "h0_unmarked", "d_low": 0.5 + 0.01 * t, "log10_pfa_low": -0.1},
            {**base, "role": "h0_keys", "d_low": list(rng.uniform(0.4, 0.6, 3)),
             "log10_pfa_low": [-0.3] * 3},
            {**base, "role": "h0_batch", "d_low": list(rng.uniform(0.4, 0.6, 200)),
             "log10_pfa_low": [-0.2] * 200},
        ]  # fmt: skip
        out.append({"mesh": "m", "attack": EMBEDDING, "trial": t, "role": embed_role(0.01),
                    "mrms": 1e-4 * (t + 1)})  # fmt: skip
    if drop is not None:
        out = [r for r in out if (r["trial"], r["role"]) != drop]
    return out


def test_collect_cells_in_trial_order_and_complete_trials_only():
    recs = _records(np.random.default_rng(0), n_trials=3, drop=(1, "h0_batch"))
    random.Random(3).shuffle(recs)
    cell = collect_cells(recs, ["m"], ["B_noise_0.3"], 3)[("m", "B_noise_0.3")]
    assert cell.trials == [0, 2]  # trial 1 lacks its batch record
    np.testing.assert_allclose(cell.h1, [0.90, 0.92])
    np.testing.assert_allclose(cell.unmarked, [0.50, 0.52])
    assert cell.keys.shape == (6,) and cell.batch.shape == (400,) and cell.full.shape == (8,)
    np.testing.assert_allclose(cell.h1_log10_pfa, [-20.0, -22.0])


def test_summary_does_not_depend_on_record_order():
    recs = _records(np.random.default_rng(1))
    a = summarize(recs, ["m"], ["B_noise_0.3"], 2, (0.01,), 2)
    shuffled = list(recs)
    random.Random(5).shuffle(shuffled)
    b = summarize(shuffled, ["m"], ["B_noise_0.3"], 2, (0.01,), 2)
    assert json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)
    cell = a["cells"][0]
    assert cell["trials"] == 2 and cell["h1"]["median_log10_pfa"] == -20.5
    assert set(cell["h0"]) == {"full", "keys", "unmarked", "batch"}
    assert cell["h0"]["full"]["n"] == 8 and cell["h0"]["batch"]["n"] == 400


def test_embedding_summary_median_over_requested_trials():
    recs = _records(np.random.default_rng(2), n_trials=3)
    (row,) = embedding_summary(recs, ["m"], (0.01,), 2)
    assert row["n"] == 2 and row["median_mrms"] == pytest.approx(1.5e-4)
    (row,) = embedding_summary(recs, ["m"], (0.003,), 3)
    assert row["n"] == 0 and row["median_mrms"] is None
