"""Zero-bit detection from bit matches: exact binomial tail in log space, calibrated Pfa."""

import math

import numpy as np
import pytest
from scipy.stats import binom

from jaxmark.baselines import (
    ChoKey,
    ChoParams,
    binomial_log_sf,
    binomial_log_sf_table,
    binomial_threshold,
    cho2007,
    detection_from_bits,
)


@pytest.mark.parametrize("n", [1, 8, 64, 257, 1000])
def test_log_sf_matches_scipy_where_representable(n):
    m = np.arange(0, n + 2)
    ref = binom.sf(m - 1, n, 0.5)
    table = binomial_log_sf_table(n)
    ok = ref > 1e-300
    np.testing.assert_allclose(np.exp(table[ok]), ref[ok], rtol=1e-9, atol=0)
    np.testing.assert_allclose(table[ok], np.log(ref[ok]), rtol=1e-11, atol=1e-12)
    for mm in (0, 1, n // 2, n, n + 1):
        assert binomial_log_sf(mm, n) == pytest.approx(table[mm], rel=1e-12, abs=1e-12)
    assert table[0] == 0.0 and table[n + 1] == -math.inf


def test_log_sf_other_p_and_far_tail():
    np.testing.assert_allclose(
        np.exp(binomial_log_sf_table(50, 0.3)), binom.sf(np.arange(-1, 51), 50, 0.3), rtol=1e-9
    )
    # far beyond float64: P(M >= n) = 2^-n exactly
    n = 4096
    assert binomial_log_sf(n, n) / math.log(10) == pytest.approx(-n * math.log10(2), rel=1e-12)
    assert binom.sf(n - 1, n, 0.5) == 0.0  # scipy's own value underflows
    # P(M >= n - 1) = (n + 1) 2^-n
    assert binomial_log_sf(n - 1, n) == pytest.approx(math.log(n + 1) - n * math.log(2), rel=1e-12)


def test_threshold_is_smallest_count_below_pfa():
    for n in (16, 64, 128):
        for pfa in (1e-2, 1e-4, 1e-9):
            m = binomial_threshold(n, pfa)
            assert binom.sf(m - 1, n, 0.5) <= pfa
            if m > 0:
                assert binom.sf(m - 2, n, 0.5) > pfa
    assert binomial_threshold(64, 1e-9) == 56
    assert binomial_threshold(16, 1e-9) == 17  # unreachable


def test_random_bit_strings_are_calibrated():
    """Random payloads against fixed extracted bits: the measured false-alarm rate at
    the decision for Pfa 1e-2 is within 2x of 1e-2 and matches the attained level."""
    rng = np.random.default_rng(20070101)
    n, draws, pfa = 64, 20_000, 1e-2
    extracted = rng.integers(0, 2, n)
    hits, log_p = 0, []
    for _ in range(draws):
        det = detection_from_bits(extracted, rng.integers(0, 2, n), pfa)
        hits += det.watermarked
        log_p.append(det.log10_pfa)
    rate = hits / draws
    attained = binom.sf(binomial_threshold(n, pfa) - 1, n, 0.5)
    assert pfa / 2 <= rate <= 2 * pfa
    assert abs(rate - attained) <= 4 * math.sqrt(attained * (1 - attained) / draws)
    # the p-values are (discretely) uniform: P(p <= t) <= t for every t
    p = 10.0 ** np.asarray(log_p)
    for t in (0.5, 0.2, 0.05, 0.01):
        assert np.mean(p <= t) <= t * 1.1 + 3 * math.sqrt(t / draws)


def test_unmarked_meshes_with_many_keys_are_calibrated(small_blob):
    """Real detection on an unmarked mesh with many keys (key material made directly
    from random seed words: PBKDF2 on 300 secrets would take 15 s)."""
    params = ChoParams(n_bits=64)
    hits = 0
    rng = np.random.default_rng(5)
    keys = [ChoKey(rng.integers(0, 2**32, 2, dtype=np.uint64)) for _ in range(300)]
    for k in keys:
        det = cho2007.detect(small_blob, k, params, pfa=0.05)
        hits += det.watermarked
    attained = binom.sf(binomial_threshold(64, 0.05) - 1, 64, 0.5)
    assert abs(hits / len(keys) - attained) <= 4 * math.sqrt(attained / len(keys))


def test_detection_fields_and_errors():
    bits = np.array([1, 0, 1, 1, 0, 0, 1, 0])
    det = detection_from_bits(bits, bits, 1e-2)
    assert det.n_matching == 8 and det.correlation == 1.0 and det.ber == 0.0
    assert det.pfa == pytest.approx(2.0**-8) and det.watermarked and det.threshold == 8
    det = detection_from_bits(bits, 1 - bits, 1e-2)
    assert det.n_matching == 0 and det.correlation == -1.0 and det.ber == 1.0
    assert det.pfa == 1.0 and det.log10_pfa == 0.0 and not det.watermarked
    assert set(det.as_dict()) >= {"correlation", "n_matching", "pfa", "log10_pfa", "ber"}
    for bad in ([], [0, 2], [[0, 1]], ["a", "b"]):
        with pytest.raises(ValueError) as e:
            detection_from_bits(bad, bad)
        assert "\n" not in str(e.value)
    with pytest.raises(ValueError, match="bits"):
        detection_from_bits([0, 1], [0, 1, 1])
    with pytest.raises(ValueError, match="pfa"):
        detection_from_bits([0, 1], [0, 1], 2.0)
    with pytest.raises(ValueError, match="n must"):
        binomial_log_sf(1, 0)


def test_batch_and_many_keys_agree_with_single_detection(small_blob):
    import jax

    from jaxmark.baselines import cho_key, log10_pfa_batch
    from jaxmark.scheme.keys import key_streams

    params = ChoParams(n_bits=32)
    rng = np.random.default_rng(11)
    bits = rng.integers(0, 2, 32)
    payloads = rng.integers(0, 2, (50, 32))
    m, lp = log10_pfa_batch(bits, payloads)
    for i in (0, 7, 49):
        det = detection_from_bits(bits, payloads[i])
        assert m[i] == det.n_matching and lp[i] == pytest.approx(det.log10_pfa, abs=1e-12)
    with pytest.raises(ValueError, match="shape"):
        log10_pfa_batch(bits, payloads[:, :5])
    # many wrong keys of the kinds the harness uses: raw uint32 keys and KeyStreams
    keys = [np.array([3, i], dtype=np.uint32) for i in range(5)]
    keys += [key_streams(jax.random.key(9)), "a secret"]
    many = cho2007.detect_many(small_blob, keys, params)
    for k, det in zip(keys, many, strict=True):
        assert det == cho2007.detect(small_blob, cho_key(k), params)
