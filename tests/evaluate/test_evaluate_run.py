"""End to end on a small mesh: the CLI entry, interruption and resume, a settings clash,
failed jobs, the process pool and the Dask cluster give the baseline's results."""

import dataclasses
import json

import numpy as np
import pytest
from eval_helpers import SMALL, small_argv, small_config, small_settings, stripped_records

import jaxmark.evaluate.trials as trials_mod
from jaxmark import Params
from jaxmark.cli import main
from jaxmark.evaluate import EvalError, run_evaluation
from jaxmark.evaluate.store import RecordStore

N_RECORDS = SMALL["trials"] * (1 + 2 * 4)  # per trial: 1 embedding + 2 attacks x 4 roles


def test_cli_writes_records_tables_and_plots(baseline):
    names = {p.name for p in baseline.iterdir()}
    assert {"records.jsonl", "run.json", "summary.json", "tables.md", "timings.md"} <= names
    with RecordStore(baseline / "records.jsonl") as st:
        assert len(st) == N_RECORDS
        h1 = [r for r in st if r["role"] == "h1"]
        keys = [r for r in st if r["role"] == "h0_keys"]
        batch = [r for r in st if r["role"] == "h0_batch"]
    assert len(h1) == 4 and all(len(r["d_low"]) == SMALL["wrong_keys"] for r in keys)
    assert all(len(r["d_low"]) == SMALL["h0_sequences"] for r in batch)
    # similarity only: the right key finds the mark, the wrong keys and sequences do not
    sim = [r["d_low"] for r in h1 if r["attack"] == "A_similarity"]
    assert min(sim) > 0.99
    assert max(max(r["d_low"]) for r in keys) < 0.9
    assert np.mean([np.mean(r["d_low"]) for r in batch]) == pytest.approx(0.5, abs=0.05)
    tables = (baseline / "tables.md").read_text()
    assert "| A. similarity only | " in tables and "| B. noise 0.3% | " in tables
    assert "## Table II" in tables and "| 0.01 | " in tables
    summary = json.loads((baseline / "summary.json").read_text())
    cell = summary["cells"][0]
    assert cell["trials"] == 2 and cell["h0"]["full"]["log10_eer"] < -3
    assert list((baseline / "cache").glob("blob-t*.npz"))
    pytest.importorskip("matplotlib", reason="plots need matplotlib")
    pngs = sorted(p.name for p in (baseline / "plots").glob("*.png"))
    assert pngs == ["hist_blob.png", "pfa_threshold.png", "roc_blob.png"]
    assert all((baseline / "plots" / n).read_bytes()[:4] == b"\x89PNG" for n in pngs)


def test_interrupted_run_resumes_to_the_same_tables(baseline, blob_file, tmp_path, monkeypatch):
    out = tmp_path / "run"
    real_attack, real_embed = trials_mod.run_attack_job, trials_mod.run_embed_job
    calls = {"attack": 0, "embed": 0}

    def attack_then_interrupt(*args):
        calls["attack"] += 1
        if calls["attack"] == 3:  # the first attack of trial 1: Ctrl-C
            raise KeyboardInterrupt
        return real_attack(*args)

    monkeypatch.setattr(trials_mod, "run_attack_job", attack_then_interrupt)
    with pytest.raises(KeyboardInterrupt):
        run_evaluation(small_config(blob_file, out))
    with RecordStore(out / "records.jsonl") as st:
        done = len(st)
    assert done == 1 + 4 + 4 + 1  # trial 0 complete, trial 1's embedding
    assert not (out / "tables.md").exists()
    # and a write torn by the kill: the next run must drop it
    with open(out / "records.jsonl", "a") as fh:
        fh.write('{"mesh": "blob", "attack": "B_noise_0.3", "trial": 1, "ro')

    def counting(name, real):
        def f(*args):
            calls[name] += 1
            return real(*args)

        return f

    calls.update(attack=0, embed=0)
    monkeypatch.setattr(trials_mod, "run_attack_job", counting("attack", real_attack))
    monkeypatch.setattr(trials_mod, "run_embed_job", counting("embed", real_embed))
    res = run_evaluation(small_config(blob_file, out))
    assert res.backend == "inline"
    assert calls == {"attack": 2, "embed": 0}  # only what was missing; embedding from cache
    assert res.new_records == N_RECORDS - done and not res.failures
    assert stripped_records(out) == stripped_records(baseline)
    assert (out / "tables.md").read_text() == (baseline / "tables.md").read_text()
    assert (out / "summary.json").read_text() == (baseline / "summary.json").read_text()
    # a third run has nothing to do
    calls.update(attack=0, embed=0)
    again = run_evaluation(small_config(blob_file, out))
    assert again.new_records == 0 and again.backend is None
    assert calls == {"attack": 0, "embed": 0}


def test_other_settings_into_the_same_folder_are_refused(baseline, blob_file, capsys):
    argv = small_argv(blob_file, baseline)
    argv[argv.index("--wrong-keys") + 1] = "5"
    before = (baseline / "records.jsonl").read_bytes()
    assert main(argv) == 2
    assert "other settings (wrong_keys)" in capsys.readouterr().err
    assert (baseline / "records.jsonl").read_bytes() == before
    other = dataclasses.replace(small_settings(), params=Params(n_patches=4, n_high=8))
    with pytest.raises(EvalError, match="params"):
        run_evaluation(small_config(blob_file, baseline, settings=other))


def test_cli_rejects_a_missing_mesh_and_an_unknown_attack(tmp_path, capsys):
    base = ["evaluate", "--out", str(tmp_path / "o"), "--no-progress"]
    assert main([*base, "--meshes", str(tmp_path / "nope.obj")]) == 2
    assert "not found" in capsys.readouterr().err
    mesh = tmp_path / "m.obj"
    mesh.write_text("v 0 0 0\n")
    assert main([*base, "--meshes", str(mesh), "--attacks", "Q"]) == 2
    assert "unknown attack" in capsys.readouterr().err


def test_failed_jobs_are_logged_and_retried(blob_file, tmp_path, monkeypatch):
    out = tmp_path / "fail"

    def broken(*args):
        raise RuntimeError("simulated failure")

    monkeypatch.setattr(trials_mod, "run_embed_job", broken)
    cfg = small_config(blob_file, out, trials=1, attacks=("A_similarity",))
    res = run_evaluation(cfg)
    errors = [json.loads(x) for x in (out / "errors.jsonl").read_text().splitlines()]
    assert len(res.failures) == len(errors) == 2  # the embedding and the attack it blocked
    assert "simulated failure" in errors[0]["error"] and errors[0]["trial"] == 0
    assert "its embedding failed" in errors[1]["error"]
    assert res.new_records == 0
    assert "| A. similarity only | — (—) |" in (out / "tables.md").read_text()


def _subset(records, trials, attacks):
    return {k: v for k, v in records.items()
            if k[2] in trials and (k[1] in attacks or k[1] == "(embedding)")}  # fmt: skip


def test_process_pool_gives_the_baseline_records(baseline, blob_file, tmp_path):
    """An attack job in a spawned worker process of a 2-worker pool. The trial's
    embedding record and cached marked mesh are taken from the baseline (a resumed
    run), so that the test pays for one cold worker only (start, compiles)."""
    import shutil

    out = tmp_path / "pool"
    out.mkdir()
    shutil.copy(baseline / "run.json", out / "run.json")
    shutil.copytree(baseline / "cache", out / "cache")
    with RecordStore(baseline / "records.jsonl") as src, RecordStore(out / "records.jsonl") as dst:
        for r in src:
            if r["attack"] == "(embedding)" and r["trial"] == 0:
                dst.append(r)
    cfg = small_config(blob_file, out, trials=1, attacks=("B_noise_0.3",), workers=2)
    res = run_evaluation(cfg)
    assert res.backend == "processes (1)"  # one job: one worker process spawned
    assert not res.failures and res.new_records == 4
    got = stripped_records(out)
    assert got == _subset(stripped_records(baseline), {0}, {"B_noise_0.3"})
    assert len(got) == 5


def test_dask_cluster_gives_the_baseline_records(baseline, blob_file, tmp_path):
    """Embedding and attack jobs on a dask.distributed LocalCluster (in-process workers)."""
    distributed = pytest.importorskip(
        "dask.distributed", reason="dask[distributed] is not installed (optional)"
    )
    out = tmp_path / "dask"
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=2, processes=False, protocol="tcp", dashboard_address=None
    ) as cluster:
        cfg = small_config(blob_file, out, trials=1, attacks=("B_noise_0.3",),
                           scheduler=cluster.scheduler_address)  # fmt: skip
        res = run_evaluation(cfg)
    assert res.backend.startswith("dask (tcp://") and not res.failures
    got = stripped_records(out)
    assert got == _subset(stripped_records(baseline), {0}, {"B_noise_0.3"})
    assert len(got) == 5


def test_changed_scheme_code_is_warned_about(baseline, blob_file, tmp_path, capsys):
    import shutil

    out = tmp_path / "copy"
    shutil.copytree(baseline, out)
    run = json.loads((out / "run.json").read_text())
    run["code"] = "0123456789abcdef"
    (out / "run.json").write_text(json.dumps(run))
    res = run_evaluation(small_config(blob_file, out))
    assert res.new_records == 0 and res.backend is None
    assert "the scheme's code changed" in capsys.readouterr().err
    assert json.loads((out / "run.json").read_text())["code"] != "0123456789abcdef"
    assert (out / "tables.md").read_text() == (baseline / "tables.md").read_text()


@pytest.mark.slow
def test_ctrl_c_on_a_process_pool_run_then_resume(baseline, blob_file, tmp_path):
    """A real Ctrl-C: SIGINT to the process group of ``jaxmark evaluate`` with two
    worker processes, after its third record; exit status 130, no worker left; a
    second run finishes with the baseline's tables. (About a minute: -m slow.)"""
    import os
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "sigint"
    argv = small_argv(blob_file, out)
    argv[argv.index("--workers") + 1] = "2"
    # Python's own SIGINT handler, even where this test runs with SIGINT ignored (a
    # shell's background job), which a child would inherit.
    launch = (
        "import signal, sys; signal.signal(signal.SIGINT, signal.default_int_handler); "
        "from jaxmark.cli import main; sys.exit(main(sys.argv[1:]))"
    )
    cmd = [sys.executable, "-c", launch, *argv, "--no-plots"]
    proc = subprocess.Popen(cmd, start_new_session=True, stderr=subprocess.PIPE)
    records = out / "records.jsonl"
    deadline = time.time() + 300
    while time.time() < deadline and proc.poll() is None:
        if records.exists() and len(records.read_text().splitlines()) >= 3:
            break
        time.sleep(0.2)
    assert proc.poll() is None, "the run ended before it could be interrupted"
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130 and b"run the same command again" in err
    for _ in range(100):  # the whole group goes: no worker is left behind
        try:
            os.killpg(proc.pid, 0)
        except ProcessLookupError:
            break
        time.sleep(0.1)
    else:
        pytest.fail("processes of the interrupted run are still alive after 10 s")
    done = len(records.read_text().splitlines())
    assert 3 <= done < N_RECORDS
    assert main(argv) == 0
    assert (out / "tables.md").read_text() == (baseline / "tables.md").read_text()
    assert stripped_records(out) == stripped_records(baseline)
