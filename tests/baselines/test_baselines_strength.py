"""Equal-distortion operating points: bisection on MRMS, for Cho's alpha or any strength."""

import numpy as np
import pytest

import jaxmark
from jaxmark.baselines import ChoParams, cho2007, find_strength
from jaxmark.metrics import mrms

N_SAMPLES = 20_000


@pytest.mark.parametrize("method", ["mean", "variance"])
def test_cho_strength_hits_target_mrms(small_blob, key, method):
    params = ChoParams(method=method, n_bits=32)
    # a target above the distortion floor (alpha -> 0 still moves the bins whose own
    # statistic lies on the wrong side) and below the MRMS at alpha = 0.1
    low = cho2007.embed(small_blob, key, params=params.replace(alpha=0.01))
    high = cho2007.embed(small_blob, key, params=params.replace(alpha=0.1))
    m_low, m_high = (
        mrms(small_blob.vertices, small_blob.faces, m.vertices, m.faces, n_samples=N_SAMPLES)
        for m in (low, high)
    )
    assert m_low < m_high
    target = float(np.sqrt(m_low * m_high))
    search = cho2007.strength_for_mrms(
        small_blob, key, target, params, rtol=0.02, n_samples=N_SAMPLES, return_search=True
    )
    assert search.converged and search.relative_error <= 0.02
    assert 0.01 < search.strength < 0.1
    again = cho2007.embed(small_blob, key, params=params.replace(alpha=search.strength))
    measured = mrms(
        small_blob.vertices, small_blob.faces, again.vertices, again.faces, n_samples=N_SAMPLES
    )
    assert measured == pytest.approx(target, rel=0.02)
    alpha = cho2007.strength_for_mrms(small_blob, key, target, params, n_samples=N_SAMPLES)
    assert alpha == search.strength


def test_generic_strength_for_any_method(small_blob):
    """A callable strength -> Mesh, as jaxmark's Params(strength=...) would be wrapped:
    here a smooth radial bump whose MRMS is proportional to the strength."""
    v = np.asarray(small_blob.vertices)
    c = v.mean(0)
    bump = np.sin(5 * v[:, 0])[:, None] * (v - c)
    calls = []

    def embed(s):
        calls.append(s)
        return small_blob.with_vertices(v + s * bump)

    target = 3e-4
    res = find_strength(small_blob, target, embed, lo=1e-6, hi=1e-5, rtol=0.01, n_samples=N_SAMPLES)
    assert res.converged and abs(res.mrms - target) <= 0.01 * target
    assert res.evaluations == len(calls) == len(res.history)
    assert res.history[0][0] == 1e-5  # hi grew from the initial bracket


def test_strength_out_of_reach_and_bad_arguments(small_blob, key):
    params = ChoParams(n_bits=32)
    with pytest.raises(ValueError, match="out of reach") as e:
        cho2007.strength_for_mrms(small_blob, key, 0.5, params, n_samples=2000)
    assert "\n" not in str(e.value)
    with pytest.raises(ValueError, match="out of reach"):  # below Cho's distortion floor
        cho2007.strength_for_mrms(small_blob, key, 1e-9, params, n_samples=2000)
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(ValueError, match="target_mrms"):
            find_strength(small_blob, bad, lambda s: small_blob, lo=0, hi=1)
    with pytest.raises(ValueError, match="lo < hi"):
        find_strength(small_blob, 1e-4, lambda s: small_blob, lo=1, hi=1)
    with pytest.raises(TypeError, match="callable"):
        find_strength(small_blob, 1e-4, 3, lo=0, hi=1)
    with pytest.raises(TypeError, match="Mesh"):
        find_strength(small_blob.vertices, 1e-4, lambda s: small_blob, lo=0, hi=1)
    with pytest.raises(TypeError, match="return a jaxmark.Mesh"):
        find_strength(small_blob, 1e-4, lambda s: 1, lo=0, hi=1, n_samples=100)


def test_vertex_and_surface_centres_both_supported(small_blob, key):
    for centre in ("vertex", "surface"):
        p = ChoParams(n_bits=32, centre=centre)
        out = cho2007.embed(small_blob, key, params=p)
        assert cho2007.detect(out, key, p).ber == 0.0
    assert jaxmark.Mesh  # the fixture meshes are jaxmark Meshes
