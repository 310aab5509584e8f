"""``EvalConfig.methods`` / ``jaxmark evaluate --method``: the Cho baselines beside the
spheroidal scheme in one run, records keyed by method, resume, and the spheroidal
output unchanged by the baselines' records."""

import json
import shutil

import pytest
from eval_helpers import small_argv, small_config, stripped_records

import jaxmark
import jaxmark.evaluate.trials as trials_mod
from jaxmark.cli import main
from jaxmark.evaluate import EvalError, RecordStore, resolve_attacks, run_evaluation
from jaxmark.evaluate.store import record_key

CHO = {"cho-mean": {"n_bits": 32}, "cho-variance": {"n_bits": 32}}
N_CHO = 2 * (1 + 2 * 4)  # per method: 2 trials x (1 embedding + 2 attacks x 4 roles)


def _by_method(out, method):
    recs = stripped_records(out)
    return {k: v for k, v in recs.items() if v.get("method", "spheroidal") == method}


def test_record_keys_by_method_and_old_records(tmp_path):
    old = {"mesh": "m", "attack": "A", "trial": 0, "role": "h1", "d_low": 0.9}
    assert record_key(old) == ("m", "A", 0, "h1")
    assert record_key({**old, "method": "spheroidal"}) == ("m", "A", 0, "h1")
    assert record_key({**old, "method": "cho-mean"}) == ("m", "A", 0, "cho-mean/h1")
    with RecordStore(tmp_path / "r.jsonl") as st:
        assert st.append(old) and st.append({**old, "method": "cho-mean", "d_low": 1.0})
        assert not st.append({**old, "method": "spheroidal"})  # same key as the old record
    with RecordStore(tmp_path / "r.jsonl") as st:
        assert len(st) == 2 and st.get(("m", "A", 0, "cho-mean/h1"))["d_low"] == 1.0


def test_table3_attack_presets():
    names = resolve_attacks("table3")
    assert names == trials_mod.TABLE3_ATTACKS and len(names) == 6
    fn, kw = trials_mod.attack_preset("table3_simplification_0.5")
    assert fn.__name__ == "simplification" and kw == {"reduction": 0.5, "count": "vertices"}
    fn, kw = trials_mod.attack_preset("table3_noise_0.2")
    assert fn.__name__ == "uniform_noise" and kw == {"percent": 0.2}


def test_api_spheroidal_and_cho_mean_in_one_run(baseline, blob_file, tmp_path):
    """The baseline's run less the spheroidal records of trial 1 under attack B, resumed
    with cho-mean added: the missing spheroidal records come back as the baseline's, the
    cho-mean trials run beside them, and a spheroidal-only run of the folder then writes
    the baseline's tables again."""
    out = tmp_path / "mixed"
    out.mkdir()
    shutil.copy(baseline / "run.json", out / "run.json")
    shutil.copytree(baseline / "cache", out / "cache")
    with RecordStore(baseline / "records.jsonl") as src, RecordStore(out / "records.jsonl") as dst:
        for r in src:
            if not (r["trial"] == 1 and r["attack"] == "B_noise_0.3"):
                dst.append(r)
    cfg = small_config(blob_file, out, methods=("spheroidal", "cho-mean"), baseline_params=CHO)
    res = run_evaluation(cfg)
    assert not res.failures and res.new_records == 4 + N_CHO
    assert _by_method(out, "spheroidal") == stripped_records(baseline)
    cho = _by_method(out, "cho-mean")
    assert len(cho) == N_CHO and all(k[3].startswith("cho-mean/") for k in cho)
    h1 = [v for k, v in cho.items() if v["role"] == "h1" and v["attack"] == "A_similarity"]
    assert [r["ber"] for r in h1] == [0.0, 0.0] and all(r["d_low"] == 1.0 for r in h1)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["cells"] == json.loads((baseline / "summary.json").read_text())["cells"]
    cells = summary["methods"]["cho-mean"]["cells"]
    assert [c["ber"]["mean"] for c in cells][0] == 0.0 and cells[0]["trials"] == 2
    assert summary["methods"]["cho-mean"]["embeddings"][0]["n"] == 2
    tables = (out / "tables.md").read_text()
    base_tables = (baseline / "tables.md").read_text()
    table_one = base_tables.split("## Table I: ")[1].split("## Table II")[0]
    assert table_one in tables
    assert "## cho-mean: bit error rate after each attack" in tables
    assert "| A. similarity only | 0.0000 (max 0.0000) |" in tables
    assert "## cho-mean" in (out / "timings.md").read_text()
    # the scheme alone over the same folder: its output as before the baseline ran
    again = run_evaluation(small_config(blob_file, out))
    assert again.new_records == 0
    assert (out / "tables.md").read_text() == base_tables
    assert (out / "summary.json").read_text() == (baseline / "summary.json").read_text()


def test_cli_method_adds_cho_to_a_spheroidal_run(baseline, blob_file, tmp_path, capsys):
    out = tmp_path / "cli"
    shutil.copytree(baseline, out)
    argv = small_argv(blob_file, out) + ["--method", "spheroidal,cho-mean", "--cho-bits", "32"]
    assert main(argv) == 0
    assert f"{N_CHO} new records" in capsys.readouterr().out
    assert _by_method(out, "spheroidal") == stripped_records(baseline)
    assert len(_by_method(out, "cho-mean")) == N_CHO
    run = json.loads((out / "run.json").read_text())
    assert run["baselines"]["cho-mean"]["n_bits"] == 32
    assert main(argv) == 0  # resumed: nothing to do
    assert "0 new records" in capsys.readouterr().out
    # another alpha into the same folder is refused
    assert main([*argv, "--cho-alpha", "0.03"]) == 2
    assert "other parameters" in capsys.readouterr().err


def test_cli_rejects_unknown_method_and_cho_options_without_cho(blob_file, tmp_path, capsys):
    argv = small_argv(blob_file, tmp_path / "o")
    assert main([*argv, "--method", "spheroidal,nope"]) == 2
    assert "unknown method 'nope'" in capsys.readouterr().err
    assert main([*argv, "--cho-alpha", "0.02"]) == 2
    assert "--cho-alpha need --method" in capsys.readouterr().err
    assert main([*argv, "--method", "cho-mean", "--cho-alpha", "0.7"]) == 2
    assert "alpha" in capsys.readouterr().err
    assert not (tmp_path / "o" / "records.jsonl").exists()


def test_interrupted_cho_run_resumes_to_the_same_output(blob_file, tmp_path, monkeypatch):
    methods = ("cho-mean", "cho-variance")
    ref = tmp_path / "ref"
    run_evaluation(small_config(blob_file, ref, methods=methods, baseline_params=CHO))
    assert len(stripped_records(ref)) == 2 * N_CHO

    out = tmp_path / "run"
    real = trials_mod.run_attack_job  # one job runner for every method
    calls = {"n": 0}

    def interrupt_third(*args):
        calls["n"] += 1
        if calls["n"] == 3:
            raise KeyboardInterrupt
        return real(*args)

    monkeypatch.setattr(trials_mod, "run_attack_job", interrupt_third)
    with pytest.raises(KeyboardInterrupt):
        run_evaluation(small_config(blob_file, out, methods=methods, baseline_params=CHO))
    done = len(stripped_records(out))
    assert 0 < done < 2 * N_CHO
    monkeypatch.setattr(trials_mod, "run_attack_job", real)
    res = run_evaluation(small_config(blob_file, out, methods=methods, baseline_params=CHO))
    assert res.new_records == 2 * N_CHO - done
    assert stripped_records(out) == stripped_records(ref)
    for name in ("tables.md", "summary.json"):
        assert (out / name).read_text() == (ref / name).read_text()
    tables = (out / "tables.md").read_text()
    assert "# Evaluation: cho-mean, cho-variance" in tables and "## Table II" not in tables
    assert "## cho-variance: Table I, EER of the bit correlation" in tables
    with pytest.raises(EvalError, match="other parameters"):
        other = {"cho-mean": {"n_bits": 16}, "cho-variance": {"n_bits": 32}}
        run_evaluation(small_config(blob_file, out, methods=methods, baseline_params=other))
    with pytest.raises(EvalError, match="unknown method"):
        run_evaluation(small_config(blob_file, out, methods=("cho",)))


def test_spheroidal_method_analyses_as_its_params_say():
    """The harness detects with the analyzer ``Params.analysis`` names (it built the
    smoothed one for every Params, so a surface-analysis mark read at chance)."""
    from jaxmark.evaluate.methods import SpheroidalMethod
    from jaxmark.mesh.zoo import zoo_mesh
    from jaxmark.scheme.analysis import Analyzer
    from jaxmark.scheme.surface import SurfaceAnalyzer

    v, f = zoo_mesh("coarse")
    surface = SpheroidalMethod(jaxmark.Params(analysis="surface")).prepare(v, f)
    assert isinstance(surface.analyzer, SurfaceAnalyzer)
    smoothed = SpheroidalMethod(jaxmark.Params()).prepare(v, f)
    assert isinstance(smoothed.analyzer, Analyzer)


def test_the_tuner_refuses_the_surface_analysis():
    """The tuner's differentiable re-analysis is the smoothed one: it says so."""
    from jaxmark.mesh.zoo import zoo_mesh
    from jaxmark.tune.problem import build_problem

    v, f = zoo_mesh("coarse")
    with pytest.raises(ValueError, match="smoothed analysis only"):
        build_problem((v, f), "k", jaxmark.Params(analysis="surface"))


def test_a_suspect_too_small_to_analyse_is_a_failed_detection():
    """A suspect with fewer than 200 vertices left (simplification 97.5% of a small
    mesh) cannot be analysed: every detection on it fails (D = NaN, not watermarked,
    the reason kept), as a key that places no patch does, instead of ending the job."""
    import math

    from jaxmark.evaluate.methods import SpheroidalMethod

    v, f = jaxmark.bumpy_blob(subdivisions=2)  # 162 vertices
    method = SpheroidalMethod(jaxmark.Params(n_patches=3, n_high=8))
    prepared = method.prepare(v, f)
    found = method.detect(prepared, method.key("k"))
    assert math.isnan(found.fields["d_low"]) and found.fields["watermarked"] is False
    assert "needs at least 200" in found.error
    rows, extra = method.detect_many(prepared, [b"a", b"b"])
    assert len(rows) == 2 and extra["n_patch_errors"] == 2
    assert all(math.isnan(r["d_low"]) for r in rows)
    d, lp, _ = method.score(found, 10, 0)
    assert len(d) == 0 and len(lp) == 0
