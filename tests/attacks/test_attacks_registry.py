"""Registry and presets: every attack is a pure, seeded array function with valid output."""

import inspect

import numpy as np
import pytest

import jaxmark.attacks as attacks_pkg
from jaxmark.attacks import (
    ATTACKS,
    LIRIS_ATTACKS,
    PAPER_ATTACKS,
    PRESET_SETS,
    TABLE3_ATTACKS,
    compose,
    find_attack,
    paper_attacks,
    preset,
    resolve_presets,
)
from jaxmark.attacks.noise import uniform_noise
from jaxmark.attacks.simplification import simplification

PRESETS = {f"{group}:{k}": v for group, s in PRESET_SETS.items() for k, v in s.items()}

DETERMINISTIC = ("smoothing", "quantization", "subdivision", "simplification")


def _is_deterministic(name):
    group, preset_name = name.split(":")
    preset_name = preset_name.removeprefix("table3_")
    return group in ("liris", "table3") and preset_name.startswith(DETERMINISTIC)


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


def test_one_registry_of_presets():
    """Every preset set lives in jaxmark.attacks (the CLI and the evaluation read it)."""
    assert PRESET_SETS == {"paper": PAPER_ATTACKS, "liris": LIRIS_ATTACKS, "table3": TABLE3_ATTACKS}
    sizes = [len(s) for s in PRESET_SETS.values()]
    assert len(attacks_pkg.PRESETS) == sum(sizes)  # the sets' names do not overlap
    assert list(TABLE3_ATTACKS) == [
        "table3_simplification_0.3", "table3_simplification_0.5", "table3_simplification_0.7",
        "table3_noise_0.1", "table3_noise_0.2", "table3_noise_0.3",
    ]  # fmt: skip
    assert TABLE3_ATTACKS["table3_simplification_0.7"] == (
        simplification, {"reduction": 0.7, "count": "vertices"}
    )  # fmt: skip
    assert TABLE3_ATTACKS["table3_noise_0.1"] == (uniform_noise, {"percent": 0.1})


def test_resolve_presets():
    assert resolve_presets("paper") == tuple(PAPER_ATTACKS)
    assert resolve_presets("liris") == tuple(LIRIS_ATTACKS)
    assert resolve_presets("table3") == tuple(TABLE3_ATTACKS)
    assert resolve_presets("A, b,H,A") == ("A_similarity", "B_noise_0.3", "H_simplification_0.2")
    assert resolve_presets("table3_noise_0.2,noise_0.1,table3") == (
        "table3_noise_0.2", "noise_0.1", *(n for n in TABLE3_ATTACKS if n != "table3_noise_0.2")
    )  # fmt: skip
    with pytest.raises(ValueError, match="unknown attack 'Z'.*table3"):
        resolve_presets("Z")
    with pytest.raises(ValueError, match="unknown attack 'uniform_noise'"):
        resolve_presets("uniform_noise")  # a function, not a preset
    with pytest.raises(ValueError, match="no attack"):
        resolve_presets(" , ")


def test_preset_and_find_attack():
    fn, kw = preset("table3_noise_0.3")
    assert fn is uniform_noise and kw == {"percent": 0.3}
    kw["percent"] = 9.0  # a fresh dict: the registry is untouched
    assert preset("table3_noise_0.3")[1] == {"percent": 0.3}
    assert find_attack("B_noise_0.3") == preset("B_noise_0.3")
    assert find_attack("uniform_noise") == (uniform_noise, {})
    with pytest.raises(ValueError, match="unknown attack preset 'uniform_noise'"):
        preset("uniform_noise")
    with pytest.raises(
        ValueError, match="unknown attack 'nope'; choose one of: .*table3_noise_0.1"
    ):
        find_attack("nope")
