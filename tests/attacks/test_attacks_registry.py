"""Registry and presets: every attack is a pure, seeded array function with valid output."""

import inspect

import numpy as np
import pytest

from jaxmark.attacks import ATTACKS, LIRIS_ATTACKS, PAPER_ATTACKS, compose, paper_attacks
from jaxmark.attacks.noise import uniform_noise

PRESETS = {f"paper:{k}": v for k, v in PAPER_ATTACKS.items()}
PRESETS |= {f"liris:{k}": v for k, v in LIRIS_ATTACKS.items()}

DETERMINISTIC = ("smoothing", "quantization", "subdivision", "simplification")


def _is_deterministic(name):
    return name.startswith("liris:") and name.split(":")[1].startswith(DETERMINISTIC)


def test_names():
    assert set(ATTACKS) == {
        "similarity_transform",
        "random_similarity",
        "liris_similarity",
        "uniform_noise",
        "liris_noise",
        "taubin_smoothing",
        "laplacian_smoothing",
        "quantization",
        "simplification",
        "loop_subdivision",
        "sqrt3_subdivision",
        "midpoint_subdivision",
        "cropping",
        "reordering",
        "compose",
    }
    assert [k[0] for k in PAPER_ATTACKS] == list("ABCDEFGHIJK")
    assert len(LIRIS_ATTACKS) == 1 + 4 + 1 + 4 + 5 + 3 + 7 + 3


@pytest.mark.parametrize("name", sorted(ATTACKS))
def test_signature(name):
    params = list(inspect.signature(ATTACKS[name]).parameters.values())
    assert [p.name for p in params[:2]] == ["vertices", "faces"]
    assert all(p.kind is p.KEYWORD_ONLY for p in params[2:])
    assert "seed" in [p.name for p in params[2:]]
    assert ATTACKS[name].__doc__


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_preset_runs_valid_deterministic(name, small_sphere, valid_mesh):
    v, f = small_sphere
    v_in, f_in = v.copy(), f.copy()
    fn, params = PRESETS[name]
    u1, g1 = fn(v, f, **params, seed=11)
    np.testing.assert_array_equal(v, v_in)  # inputs untouched
    np.testing.assert_array_equal(f, f_in)
    valid_mesh(u1, g1, manifold=True)
    assert g1.dtype == np.int64
    u2, g2 = fn(v, f, **params, seed=11)
    np.testing.assert_array_equal(u1, u2)
    np.testing.assert_array_equal(g1, g2)
    u3, g3 = fn(v, f, **params, seed=12)
    same = u3.shape == u1.shape and np.array_equal(u3, u1) and np.array_equal(g3, g1)
    assert same == _is_deterministic(name)


def test_combinations_follow_table_one():
    _, j = PAPER_ATTACKS["J_H+B"]
    _, h = PAPER_ATTACKS["H_simplification_0.2"]
    _, b = PAPER_ATTACKS["B_noise_0.3"]
    _, k = PAPER_ATTACKS["K_H+E"]
    _, e = PAPER_ATTACKS["E_taubin_2"]
    assert j["steps"] == h["steps"] + b["steps"]
    assert k["steps"] == h["steps"] + e["steps"]
    assert h["steps"][0][1] == {"reduction": 0.2, "count": "vertices"}
    assert all(p["then_similarity"] for _, p in PAPER_ATTACKS.values())
    assert not any(p["then_similarity"] for _, p in paper_attacks(similarity=False).values())


def test_compose(small_sphere):
    v, f = small_sphere
    u, g = compose(v, f, steps=(), seed=0)
    np.testing.assert_array_equal(u, v)
    by_name, _ = compose(v, f, steps=[("uniform_noise", {"percent": 0.5})], seed=4)
    by_func, _ = compose(v, f, steps=[(uniform_noise, {"percent": 0.5})], seed=4)
    np.testing.assert_array_equal(by_name, by_func)
    assert not np.array_equal(by_name, v)
    with pytest.raises(KeyError):
        compose(v, f, steps=[("no_such_attack", {})], seed=0)
    # The paper's protocol: the chain ends with a similarity (distances rescaled).
    sim, _ = compose(v, f, then_similarity=True, seed=4)
    ratio = np.linalg.norm(sim[0] - sim[1]) / np.linalg.norm(v[0] - v[1])
    ratio2 = np.linalg.norm(sim[2] - sim[5]) / np.linalg.norm(v[2] - v[5])
    assert ratio == pytest.approx(ratio2)
