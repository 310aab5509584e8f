"""Cho, Prost and Jung 2007, Methods I and II: round trip, paper's procedure, invariances."""

import warnings

import numpy as np
import pytest

import jaxmark
from jaxmark.attacks import reordering, similarity_transform, uniform_noise
from jaxmark.attacks.similarity import axis_angle_matrix
from jaxmark.baselines import ChoParams, ChoWarning, cho2007, cho_key, default_payload, get_method


def _mesh(v, f):
    return jaxmark.Mesh(v, f)


# ---------------------------------------------------------------------------- round trip


def test_round_trip_recovers_every_bit(marked, key):
    params, payload, mesh, trace = marked
    ext = cho2007.extract(mesh, key, params)
    assert ext.bits.dtype == np.uint8 and ext.bits.shape == (params.n_bits,)
    np.testing.assert_array_equal(ext.bits, payload)
    assert trace.converged and not trace.empty_bins and not trace.unreached_bins
    assert np.all(trace.margin >= 0)
    det = cho2007.detect(mesh, key, params, payload=payload)
    assert det.ber == 0.0 and det.n_matching == 64 and det.correlation == 1.0
    assert det.watermarked and det.log10_pfa == pytest.approx(-64 * np.log10(2))


@pytest.mark.parametrize("method", ["mean", "variance"])
@pytest.mark.parametrize("centre", ["surface", "vertex"])
def test_default_payload_zero_bit_detection(small_blob, key, method, centre):
    params = ChoParams(method=method, n_bits=32, centre=centre)
    mesh = cho2007.embed(small_blob, key, params=params)
    np.testing.assert_array_equal(cho2007.extract(mesh, key, params).bits, default_payload(key, 32))
    det = cho2007.detect(mesh, key, params)
    assert det.watermarked and det.ber == 0.0
    assert not cho2007.detect(small_blob, key, params).watermarked  # unmarked original


def test_statistic_is_the_bin_moment(marked, key):
    params, payload, mesh, _ = marked
    ext = cho2007.extract(mesh, key, params)
    coded = (ext.statistic > params.neutral).astype(np.uint8)
    mask = coded ^ payload  # what the key XOR-ed onto the payload
    assert np.all(np.abs(ext.statistic - params.neutral) >= params.alpha - 1e-12)
    no_scramble = params.replace(scramble=False)
    m2 = cho2007.embed(mesh, key, payload, no_scramble)
    assert not np.array_equal(mask, np.zeros_like(mask))
    np.testing.assert_array_equal(
        (cho2007.extract(m2, key, no_scramble).statistic > params.neutral).astype(np.uint8),
        payload,
    )


# ---------------------------------------------------------------------- the paper's steps


def _reference_k(mesh, bits, params):
    """The paper's procedure written out literally: centre, equal-width bins, normalise,
    then step k by delta_k one step at a time until the target is met."""
    v = np.asarray(mesh.vertices)
    f = np.asarray(mesh.faces)
    t = v[f]
    area = 0.5 * np.linalg.norm(np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]), axis=1)
    c = (area[:, None] * t.mean(axis=1)).sum(0) / area.sum()
    rho = np.linalg.norm(v - c, axis=1)
    n = params.n_bits
    w = (rho.max() - rho.min()) / n
    ks = []
    for b in range(n):
        lo = rho.min() + b * w
        inside = (rho >= lo) & (rho < lo + w) & (rho > rho.min()) & (rho < rho.max())
        x = (rho[inside] - lo) / w
        if params.method == "variance":
            x = 2 * x - 1

        def stat(k, x=x):
            y = np.sign(x) * np.abs(x) ** k
            return np.mean(y) if params.method == "mean" else np.mean(y**2)

        c0 = params.neutral
        k, it = 1.0, 0
        if bits[b]:
            while stat(k) < c0 + params.alpha and it < params.max_iter:
                k -= params.delta_k
                it += 1
        else:
            while stat(k) > c0 - params.alpha and it < params.max_iter:
                k += params.delta_k
                it += 1
        ks.append(k)
    return np.array(ks)


@pytest.mark.parametrize("method", ["mean", "variance"])
def test_k_equals_the_papers_stepping(small_blob, key, method):
    params = ChoParams(method=method, n_bits=16, scramble=False, max_passes=1, alpha=0.08)
    payload = np.random.default_rng(1).integers(0, 2, 16)
    _, trace = cho2007.embed(small_blob, key, payload, params, return_trace=True)
    ref = _reference_k(small_blob, payload, params)
    np.testing.assert_allclose(trace.k_first, ref, atol=1e-9)
    assert np.any(trace.k_first < 1) and np.any(trace.k_first > 1)


def test_norms_change_along_directions_from_the_centre(small_blob, key):
    """Only norms about the (area-weighted) centre change; the two extreme vertices stay."""
    params = ChoParams(n_bits=16, max_passes=1)
    out = cho2007.embed(small_blob, key, params=params)
    v, f = np.asarray(small_blob.vertices), np.asarray(small_blob.faces)
    t = v[f]
    area = 0.5 * np.linalg.norm(np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]), axis=1)
    c = (area[:, None] * t.mean(axis=1)).sum(0) / area.sum()
    d0, d1 = v - c, np.asarray(out.vertices) - c
    cross = np.linalg.norm(np.cross(d0, d1), axis=1) / (np.linalg.norm(d0, axis=1) ** 2)
    assert cross.max() < 1e-12
    assert np.all(np.einsum("ij,ij->i", d0, d1) > 0)
    rho = np.linalg.norm(d0, axis=1)
    for i in (rho.argmin(), rho.argmax()):
        np.testing.assert_array_equal(out.vertices[i], small_blob.vertices[i])
    assert not np.allclose(out.vertices, small_blob.vertices)
    np.testing.assert_array_equal(out.faces, small_blob.faces)


def test_unreferenced_vertices_are_ignored_and_kept(small_blob, key):
    params = ChoParams(n_bits=16)
    extra = np.array([[50.0, 0.0, 0.0], [0.0, -40.0, 3.0]])
    padded = _mesh(np.vstack([small_blob.vertices, extra]), small_blob.faces)
    a = cho2007.embed(small_blob, key, params=params)
    b = cho2007.embed(padded, key, params=params)
    np.testing.assert_array_equal(b.vertices[-2:], extra)
    np.testing.assert_allclose(b.vertices[:-2], a.vertices, atol=1e-12)
    np.testing.assert_array_equal(
        cho2007.extract(b, key, params).bits, cho2007.extract(a, key, params).bits
    )


def test_max_passes_one_is_the_papers_single_pass(blob, key):
    """One pass about the original centre; more passes fix what the centre's move broke."""
    params = ChoParams(n_bits=64)
    _, one = cho2007.embed(blob, key, params=params.replace(max_passes=1), return_trace=True)
    _, many = cho2007.embed(blob, key, params=params, return_trace=True)
    assert one.passes == 1 and not one.converged and np.nanmin(one.margin) < 0
    assert 1 < many.passes <= params.max_passes and many.converged
    assert np.nanmin(many.margin) >= 0


# ---------------------------------------------------------------------------- robustness


def test_similarity_transform_keeps_every_bit(marked, key):
    params, payload, mesh, _ = marked
    rot = axis_angle_matrix([0.3, -1.0, 0.5], 2.1)
    v, f = similarity_transform(
        mesh.vertices, mesh.faces, rotation=rot, scale=3.7, translation=(100.0, -20.0, 7.0)
    )
    np.testing.assert_array_equal(cho2007.extract(_mesh(v, f), key, params).bits, payload)


def test_translation_alone_breaks_norms_from_the_origin_but_not_ours(marked, key):
    params, payload, mesh, _ = marked
    moved = _mesh(np.asarray(mesh.vertices) + np.array([5.0, 5.0, 5.0]), mesh.faces)
    np.testing.assert_array_equal(cho2007.extract(moved, key, params).bits, payload)


def test_reordering_keeps_every_bit(marked, key):
    params, payload, mesh, _ = marked
    v, f = reordering(mesh.vertices, mesh.faces, seed=3)
    np.testing.assert_array_equal(cho2007.extract(_mesh(v, f), key, params).bits, payload)


def test_small_noise_keeps_ber_low(marked, key):
    params, payload, mesh, _ = marked
    bers = []
    for seed in range(3):
        v, f = uniform_noise(mesh.vertices, mesh.faces, percent=0.05, seed=seed)
        bers.append(cho2007.detect(_mesh(v, f), key, params, payload=payload).ber)
    assert max(bers) <= 2 / 64 and np.mean(bers) <= 1 / 64
    v, f = uniform_noise(mesh.vertices, mesh.faces, percent=0.1, seed=9)
    det = cho2007.detect(_mesh(v, f), key, params, payload=payload)
    assert det.ber <= 0.1 and det.watermarked


# ------------------------------------------------------------------------------ keys


def test_wrong_key_is_not_detected(marked, key):
    params, _, mesh, _ = marked
    for secret in ("wrong 1", "wrong 2", 12345):
        det = cho2007.detect(mesh, secret, params)
        assert not det.watermarked and det.log10_pfa > -9


def test_keys_accepted_and_never_shown():
    import jax

    k1 = cho_key("s")
    assert cho_key(k1) is k1 and "s" not in repr(k1)
    jk = jaxmark.derive_key("s")
    np.testing.assert_array_equal(default_payload(jk, 16), default_payload("s", 16))
    np.testing.assert_array_equal(default_payload(b"s", 16), default_payload("s", 16))
    assert not np.array_equal(default_payload("s", 64), default_payload("t", 64))
    assert isinstance(jax.random.key_data(jk), jax.Array)


# ------------------------------------------------------------------------- bad inputs


def _one_line(excinfo):
    msg = str(excinfo.value)
    assert msg and "\n" not in msg
    return msg


@pytest.mark.parametrize(
    "kwargs, word",
    [
        ({"method": "median"}, "method"),
        ({"n_bits": 0}, "n_bits"),
        ({"n_bits": 2.5}, "n_bits"),
        ({"n_bits": True}, "n_bits"),
        ({"alpha": 0.0}, "alpha"),
        ({"alpha": 0.5}, "alpha"),
        ({"method": "variance", "alpha": 0.34}, "alpha"),
        ({"alpha": "big"}, "alpha"),
        ({"delta_k": 0}, "delta_k"),
        ({"max_iter": 0}, "max_iter"),
        ({"centre": "origin"}, "centre"),
        ({"max_passes": 0}, "max_passes"),
        ({"pfa": 1.0}, "pfa"),
        ({"scramble": "yes"}, "scramble"),
    ],
)
def test_bad_params_one_line(kwargs, word):
    with pytest.raises(ValueError) as e:
        ChoParams(**kwargs)
    assert word in _one_line(e)


def test_bad_calls_one_line(small_blob, key):
    p = ChoParams(n_bits=8)
    with pytest.raises(TypeError) as e:
        cho2007.embed(small_blob.vertices, key, params=p)
    _one_line(e)
    with pytest.raises(TypeError) as e:
        cho2007.extract(small_blob, key, {"method": "mean"})
    _one_line(e)
    with pytest.raises(ValueError) as e:
        cho2007.embed(small_blob, key, [0, 1, 1], p)
    assert "8 bits" in _one_line(e)
    with pytest.raises(ValueError) as e:
        cho2007.embed(small_blob, key, [0, 1, 2, 0, 1, 0, 1, 0], p)
    _one_line(e)
    with pytest.raises(ValueError) as e:
        cho2007.detect(small_blob, "", p)
    _one_line(e)
    with pytest.raises(TypeError) as e:
        cho2007.detect(small_blob, 1.5, p)
    _one_line(e)
    with pytest.raises(ValueError) as e:
        cho2007.detect(small_blob, key, p, pfa=0)
    _one_line(e)
    with pytest.raises(ValueError) as e:
        get_method("cho-median")
    _one_line(e)
    flat = _mesh(np.array([[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]]), [[0, 1, 2]])
    with pytest.raises(ValueError) as e:  # three vertices at one distance from the centre
        cho2007.embed(flat, key, params=p)
    _one_line(e)


def test_empty_bins_warn(key):
    v, f = jaxmark.bumpy_blob(2)  # 162 vertices for 128 bins
    params = ChoParams(n_bits=128)
    with pytest.warns(ChoWarning, match="empty"):
        out, trace = cho2007.embed(_mesh(v, f), key, params=params, return_trace=True)
    assert trace.empty_bins
    ext = cho2007.extract(out, key, params)
    assert np.isnan(ext.statistic[list(trace.empty_bins)]).all()


def test_no_warning_on_normal_meshes(small_blob, key):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        cho2007.embed(small_blob, key, params=ChoParams(n_bits=32))


# ------------------------------------------------------------------------- harness API


def test_registry_adapters(small_blob, key):
    m = get_method("cho-variance", n_bits=32)
    assert m.params.method == "variance" and m.params.n_bits == 32 and m.multibit
    stronger = m.with_strength(0.1)
    assert stronger.strength == 0.1 and m.strength == 0.05
    marked = stronger.embed(small_blob, key)
    det = stronger.detect(marked, key)
    assert det.watermarked and stronger.score(det) == pytest.approx(-det.log10_pfa)
    np.testing.assert_array_equal(stronger.extract(marked, key).bits, default_payload(key, 32))
    assert get_method("cho-mean").params.method == "mean"
    short = m.with_params(n_bits=16)  # 2^-16 > 1e-9: even 16 matches of 16 cannot decide
    det16 = short.detect(short.embed(small_blob, key), key)
    assert det16.ber == 0 and not det16.watermarked and det16.threshold == 17


# ----------------------------------------------------------------------------- bunny


@pytest.mark.parametrize("method", ["mean", "variance"])
def test_bunny_round_trip(bunny, key, method):
    params = ChoParams(method=method)
    mesh = cho2007.embed(bunny, key, params=params)
    assert cho2007.detect(mesh, key, params).ber == 0.0
    np.testing.assert_array_equal(
        mesh.vertices[~np.isin(np.arange(bunny.n_vertices), bunny.faces)],
        bunny.vertices[~np.isin(np.arange(bunny.n_vertices), bunny.faces)],
    )
