"""Trial plumbing that needs no mesh: attack names, seeds and keys, the batch H0's Pfa."""

import json

import jax
import numpy as np
import pytest

import jaxmark  # noqa: F401  (float64)
import jaxmark.evaluate.trials as trials_mod
from jaxmark import Params, SmoothingParams
from jaxmark.attacks import LIRIS_ATTACKS, PAPER_ATTACKS
from jaxmark.evaluate.methods import ChoMethod, Method, SpheroidalMethod, method_for
from jaxmark.evaluate.trials import (
    AttackJob,
    EmbedJob,
    Settings,
    batch_log10_pfa,
    derive_seed,
    raw_key,
    resolve_attacks,
    wrong_key,
)
from jaxmark.scheme.batch_detection import batch_detection_ratio
from jaxmark.scheme.detection_ratio import detection_ratio
from jaxmark.scheme.embedder import h0_mean, strengths
from jaxmark.scheme.h0_sequences import random_watermarks
from jaxmark.scheme.keys import watermark_mask


def test_resolve_attacks():
    assert resolve_attacks("paper") == tuple(PAPER_ATTACKS)
    assert resolve_attacks("liris") == tuple(LIRIS_ATTACKS)
    assert resolve_attacks("A, b,H,A") == ("A_similarity", "B_noise_0.3", "H_simplification_0.2")
    assert resolve_attacks("noise_0.1,J_H+B") == ("noise_0.1", "J_H+B")
    with pytest.raises(ValueError, match="unknown attack 'Z'"):
        resolve_attacks("Z")
    with pytest.raises(ValueError, match="no attack"):
        resolve_attacks(" , ")


def test_seeds_are_stable_and_distinct():
    # SHA-256 based: the same on every machine and in every process.
    assert derive_seed(0, "fandisk", "A_similarity", 3, "attack") == derive_seed(
        0, "fandisk", "A_similarity", 3, "attack"
    )
    seeds = {derive_seed(0, "m", "a", t, "attack") for t in range(100)}
    assert len(seeds) == 100 and all(0 <= s < 2**63 for s in seeds)
    assert derive_seed(1, "m", "a", 0) != derive_seed(0, "m", "a", 0)
    np.testing.assert_array_equal(raw_key(2**32 + 7), np.array([1, 7], dtype=np.uint32))


def test_wrong_keys_differ():
    a = np.asarray(jax.random.key_data(wrong_key(0, "m", "a", 0, 0).watermark))
    b = np.asarray(jax.random.key_data(wrong_key(0, "m", "a", 0, 1).watermark))
    assert not np.array_equal(a, b)


def test_params_round_trip_and_fingerprint():
    """Guards issue 14's second bug: ``Params`` had two (de)serializers, and the one of
    the evaluation gave ``strengths_by_degree`` back as a list, so that the round trip
    was unequal to the original and unhashable (``analyzer_for`` keys its cache by the
    params). ``Params.to_dict`` / ``from_dict`` are now the only ones: per-degree
    strengths and a non-default smoothing come back equal and hashable, also through
    the JSON text that run.json and the tuned-strengths files hold."""
    p = Params(
        n_patches=3,
        n_high=8,
        strengths_by_degree=(0.01,) + tuple(0.005 + 0.001 * n for n in range(1, 9)),
        smoothing=SmoothingParams(method="taubin", iterations=20, lam=0.5),
    )
    d = p.to_dict()
    assert isinstance(d["smoothing"], dict) and isinstance(d["strengths_by_degree"], tuple)
    for back in (Params.from_dict(d), Params.from_dict(json.loads(json.dumps(d)))):
        assert back == p and hash(back) == hash(p)
        assert isinstance(back.strengths_by_degree, tuple)
        assert isinstance(back.smoothing, SmoothingParams)
    assert Params.from_dict(Params().to_dict()) == Params()
    assert Params.from_dict({**d, "not_a_field": 1}) == p  # files of other versions
    fp = json.loads(json.dumps(Settings(p).fingerprint()))
    assert Params.from_dict(fp["params"]) == p
    assert Settings(p).fingerprint() != Settings(p, wrong_keys=5).fingerprint()


def test_batch_log10_pfa_is_each_sequence_exact_pfa():
    """The per-sequence Pfa equals detection_ratio's for that very watermark."""
    params = Params(n_patches=3, n_high=8)
    rng = np.random.default_rng(0)
    n_coef = (params.n_high + 1) ** 2
    # coefficients spread across t_min, so that which entries count depends on w
    coeffs = np.where(watermark_mask(params.n_high), 10 ** rng.uniform(-3.3, -1, (3, n_coef)), 0)
    c = strengths(params)
    rw = random_watermarks(raw_key(12345), 200, 3, params.n_high)  # the small run's B
    d_low, _ = batch_detection_ratio(coeffs, rw, c, params.t_min, params.n_low, params.n_high)
    got = batch_log10_pfa(coeffs, rw, params, block=64)  # 4 blocks
    w = np.asarray(rw.materialize())
    for b in list(range(20)) + list(range(190, 200)):
        # what detect() states for this watermark: its own sigma, the detector's H0 mean
        ref = detection_ratio(coeffs, w[b], c, params.t_min, params.n_low, params.n_high,
                              mean=h0_mean(params))  # fmt: skip
        assert float(ref.d_low) == pytest.approx(float(d_low[b]), abs=1e-12)
        assert got[b] == pytest.approx(float(ref.log10_pfa_low), rel=1e-9, abs=1e-12)
    assert np.all(got < 0) and np.unique(got).size == 200


def test_one_job_runner_for_every_method():
    """The scheme and the baselines go through the same two job functions, each method
    behind its :class:`Method` adapter (the twin runners of each had drifted apart)."""
    members = [n for n in vars(Method) if not n.startswith("_")]
    members += list(Method.__annotations__)
    s = Settings(Params(n_patches=3, n_high=8))
    sph = method_for(EmbedJob("m", 0, 0.01, s))
    cho = method_for(AttackJob("m", "A_similarity", 0, 0, s, method="cho-mean"))
    assert isinstance(sph, SpheroidalMethod) and isinstance(cho, ChoMethod)
    for m in (sph, cho):
        missing = [n for n in members if not hasattr(m, n)]
        assert not missing, (m.name, missing)
    assert (sph.name, cho.name) == ("spheroidal", "cho-mean")
    assert (sph.embed_role(0.01), cho.embed_role(0.05)) == ("embed c=0.01", "embed alpha=0.05")
    assert sph.params is s.params and cho.baseline.params.n_bits == 64
    assert not [n for n in dir(trials_mod) if n.startswith("run_baseline")]
