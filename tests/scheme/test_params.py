"""Params: the removed reference-spheroid options and the dict round trip."""

import json

import pytest

from jaxmark.evaluate.files import check_run_file
from jaxmark.evaluate.trials import Settings
from jaxmark.scheme.params import Params


def test_alpha_and_b_are_gone():
    # They changed nothing (the analysis depends on eps alone): no option, no attribute.
    with pytest.raises(TypeError, match="alpha"):
        Params(alpha=1.0)
    assert not hasattr(Params(), "alpha") and not hasattr(Params(), "b")
    assert "alpha" not in Params().to_dict()
    with pytest.raises(ValueError, match="eps"):
        Params(eps=1.5)


def test_dicts_with_alpha_still_load(tmp_path):
    d = json.loads(json.dumps({**Params(n_patches=3).to_dict(), "alpha": 1.0}))
    assert Params.from_dict(d) == Params(n_patches=3)
    # A run folder written while alpha was a field resumes with the same settings.
    settings = Settings(params=Params(n_patches=3))
    check_run_file(tmp_path, settings, {"m": "0" * 16})
    run = json.loads((tmp_path / "run.json").read_text())
    run["settings"]["params"]["alpha"] = 1.0
    (tmp_path / "run.json").write_text(json.dumps(run))
    check_run_file(tmp_path, settings, {"m": "0" * 16})
    with pytest.raises(Exception, match="other settings"):
        check_run_file(tmp_path, Settings(params=Params(n_patches=4)), {"m": "0" * 16})


def test_patches_needed_is_half_of_k_unless_set():
    assert Params().patches_needed == 4 and Params(n_patches=4).patches_needed == 2
    assert Params(n_patches=1).patches_needed == 1
    assert Params(min_patches=7).patches_needed == 7
    for bad in (0, 8, 2.0):
        with pytest.raises(ValueError, match="min_patches"):
            Params(min_patches=bad)
    assert Params.from_dict(Params(min_patches=3).to_dict()) == Params(min_patches=3)
