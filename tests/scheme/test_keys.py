"""Tests of jaxmark.scheme.keys: KDF, named streams, watermark sequences (pinned values)."""

import hashlib

import jax
import numpy as np
import pytest

import jaxmark  # noqa: F401  (float64)
from jaxmark.scheme import keys

SECRET = "correct horse battery staple"
# computed once with jax 0.10.2 (threefry2x32, partitionable default) and pinned
PINNED_KEY = [2924681577, 3492080521]
PINNED_STREAMS = {
    "centres": [0.8476659737604473, 0.8401225481911512, 0.3780433716690623],
    "radii": [0.7360578479560707, 0.6741676605809854, 0.6234294908243283],
    "reference": [0.9132459614976061, 0.2976545533113655, 0.7043124142124939],
    "watermark": [0.8252415641009161, 0.6868623620595915, 0.14057323445859393],
    "strengths": [0.27272859897518553, 0.5191173339709716, 0.7867732263296323],
}
PINNED_W_PATCH0 = [
    0.0, 0.373724724119183, 0.0, -0.980314356356236, -0.3569109061834159, 0.0,
    0.8931189784559392, 0.0, 0.634016160907771, 0.044583442038972354, 0.0,
    0.2135278173221895, 0.0, 0.7584246742619447, 0.0, 0.5265176510344047,
]  # fmt: skip


def key_words(key):
    return np.asarray(jax.random.key_data(key)).tolist()


def test_derive_key_is_pbkdf2_sha256_and_pinned():
    raw = hashlib.pbkdf2_hmac("sha256", SECRET.encode(), b"jaxmark-v1", 100_000, dklen=8)
    words = [int.from_bytes(raw[:4], "big"), int.from_bytes(raw[4:], "big")]
    assert words == PINNED_KEY
    assert key_words(keys.derive_key(SECRET)) == PINNED_KEY
    assert keys.KDF_SALT == b"jaxmark-v1" and keys.KDF_ITERATIONS == 100_000


def test_derive_key_input_forms():
    assert key_words(keys.derive_key(SECRET.encode("utf-8"))) == PINNED_KEY
    assert key_words(keys.derive_key(bytearray(SECRET.encode()))) == PINNED_KEY
    assert key_words(keys.derive_key(12345)) == key_words(keys.derive_key("12345"))
    assert key_words(keys.derive_key(np.int64(-7))) == key_words(keys.derive_key(b"-7"))
    assert key_words(keys.derive_key(12345)) == [2250462944, 480991829]
    assert key_words(keys.derive_key(b"\x00\xff")) == [3129103903, 3007061031]
    assert key_words(keys.derive_key("a")) != key_words(keys.derive_key("b"))
    assert key_words(keys.derive_key("é")) == key_words(keys.derive_key("é".encode()))


@pytest.mark.parametrize(
    "bad, exc",
    [
        ("", ValueError),
        (b"", ValueError),
        (True, TypeError),
        (3.14159265, TypeError),
        (None, TypeError),
        (["hunter2-topsecret"], TypeError),
        ({"pw": "hunter2-topsecret"}, TypeError),
    ],
)
def test_derive_key_rejects_bad_secrets_without_echoing_them(bad, exc):
    with pytest.raises(exc) as info:
        keys.derive_key(bad)
    msg = str(info.value)
    assert "\n" not in msg and 0 < len(msg) < 120
    assert "hunter2" not in msg and "3.14159" not in msg and "True" not in msg


def test_key_streams_pinned_values():
    st = keys.key_streams(keys.derive_key(SECRET))
    assert st._fields == keys.STREAM_NAMES
    for name, want in PINNED_STREAMS.items():
        got = np.asarray(jax.random.uniform(getattr(st, name), (3,))).tolist()
        assert got == want, name
    # the documented construction: stream i = fold_in(key, i)
    base = keys.derive_key(SECRET)
    for i, name in enumerate(keys.STREAM_NAMES):
        assert key_words(getattr(st, name)) == key_words(jax.random.fold_in(base, i))
    # a secret is accepted directly, and so is a raw uint32[2] key
    assert key_words(keys.key_streams(SECRET).watermark) == key_words(st.watermark)
    raw = jax.random.key_data(base)
    assert key_words(keys.key_streams(raw).radii) == key_words(st.radii)


def test_streams_independent_and_secrets_differ():
    a = keys.key_streams("alice")
    b = keys.key_streams("bob")
    draws_a = {n: np.asarray(jax.random.uniform(getattr(a, n), (64,))) for n in a._fields}
    draws_b = {n: np.asarray(jax.random.uniform(getattr(b, n), (64,))) for n in b._fields}
    names = list(draws_a)
    for i, n in enumerate(names):
        assert not np.any(draws_a[n] == draws_b[n])
        for m in names[i + 1 :]:
            assert not np.any(draws_a[n] == draws_a[m])
            r = np.corrcoef(draws_a[n], draws_a[m])[0, 1]
            assert abs(r) < 0.5


def test_repr_hides_key_material():
    st = keys.key_streams(SECRET)
    text = repr(st) + str(st) + f"{st}"
    assert text.count("<key>") == 3 * 5
    for w in PINNED_KEY + key_words(st.watermark) + key_words(st.centres):
        assert str(w) not in text
    assert "centres" in text and "strengths" in text


def test_watermark_sequence_layout_and_pinned_values():
    st = keys.key_streams(SECRET)
    w = np.asarray(keys.watermark_sequence(st, 2, 3))
    assert w.shape == (2, 16) and w.dtype == np.float64
    assert w[0].tolist() == PINNED_W_PATCH0
    mask = keys.watermark_mask(3)
    assert np.all(w[:, ~mask] == 0) and np.all(w[:, mask] != 0)
    assert np.all((w >= -1) & (w < 1))
    np.testing.assert_array_equal(keys.watermark_sequence(st, 2, 3), w)  # deterministic
    big = np.asarray(keys.watermark_sequence(st, 7, 12))[:, keys.watermark_mask(12)]
    assert abs(big.mean()) < 0.1 and abs(big.var() - 1 / 3) < 0.05
    assert big.min() < -0.95 and big.max() > 0.95
    other = np.asarray(keys.watermark_sequence(keys.key_streams("other"), 2, 3))
    assert not np.any(other[:, mask] == w[:, mask])
    with pytest.raises(TypeError):
        keys.watermark_sequence(keys.derive_key(SECRET), 2, 3)
    with pytest.raises(ValueError):
        keys.watermark_sequence(st, 0, 3)


def test_layout_helpers():
    n, m = keys.degree_order(3)
    assert keys.n_coefficients(3) == 16 == n.size
    for k in range(16):
        assert n[k] * n[k] + n[k] + m[k] == k
    mask = keys.watermark_mask(3)
    assert mask.tolist() == [(nn >= 1 and (nn + mm) % 2 == 0) for nn, mm in zip(n, m, strict=True)]
    assert keys.watermark_mask(12).sum() == sum(k + 1 for k in range(1, 13))
    with pytest.raises(ValueError):
        keys.degree_order(-1)


def test_full_layout_scatters_the_analysed_rows_in_numpy_and_jax():
    import jax.numpy as jnp

    from jaxmark.scheme.keys import full_layout
    from jaxmark.scheme.sampling import analysed_indices

    rows = analysed_indices(12)
    vals = np.arange(2 * len(rows), dtype=np.float64).reshape(2, -1) + 1.0
    out = full_layout(vals, rows, keys.n_coefficients(12))
    assert isinstance(out, np.ndarray) and out.shape == (2, keys.n_coefficients(12))
    np.testing.assert_array_equal(out[:, rows], vals)
    assert not out[:, ~keys.watermark_mask(12)].any()
    np.testing.assert_array_equal(out[:, keys.watermark_mask(12)], vals)  # rows are the mask's
    jitted = jax.jit(lambda v: full_layout(v, rows, keys.n_coefficients(12)))(jnp.asarray(vals))
    assert isinstance(jitted, jax.Array)
    np.testing.assert_array_equal(np.asarray(jitted), out)
