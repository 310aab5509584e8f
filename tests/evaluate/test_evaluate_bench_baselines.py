"""benchmarks/bench_table3.py and bench_cho_liris.py: their functions on a procedural mesh
(the blob of the harness tests), and a clean skip without the shared meshes."""

import importlib.util
import json
import sys
from pathlib import Path

import pytest

from jaxmark import Params, load_mesh

BENCH = Path(__file__).resolve().parents[2] / "benchmarks"
SMALL = Params(n_patches=3, n_high=8)


def _load(name):
    if str(BENCH) not in sys.path:  # as when run as a script: its sibling modules import
        sys.path.insert(0, str(BENCH))
    spec = importlib.util.spec_from_file_location(name, BENCH / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def table3():
    return _load("bench_table3")


@pytest.fixture(scope="module")
def cho_liris():
    return _load("bench_cho_liris")


def test_bench_scripts_skip_without_shared_meshes(table3, cho_liris, tmp_path, capsys):
    absent = str(tmp_path / "absent")
    assert table3.main(["--shared", absent, "--out", str(tmp_path / "t3")]) == 0
    assert "skipped" in capsys.readouterr().out
    assert cho_liris.main(["--shared", absent, "--out", str(tmp_path / "cl")]) == 0
    assert "skipped" in capsys.readouterr().out
    assert not (tmp_path / "t3").exists() and not (tmp_path / "cl").exists()


def test_table3_strength_searches(table3, blob_file):
    mesh = load_mesh(blob_file)
    s = table3.cho_strength(mesh, 2e-4, "cho-variance", bits=32, n_samples=5000)
    assert s["converged"] and abs(s["mrms"] - 2e-4) <= 0.02 * 2e-4
    assert s["evaluations"] == len(s["history"]) >= 2
    c = table3.spheroidal_strength(mesh, 1.2e-4, SMALL, n_samples=5000, rtol=0.3, max_iter=3)
    assert 0 < c["strength"] < 0.05 and c["probe"][0] == 0.003
    assert c["evaluations"] <= 3 + 12  # the first bracket, or the wider fallback
    assert abs(c["mrms"] - 1.2e-4) <= 0.3 * 1.2e-4 or not c["converged"]


def test_table3_run_and_report(table3, blob_file, tmp_path):
    out = tmp_path / "t3"
    rep = table3.run_table3(
        blob_file, out, attacks="table3_noise_0.1,table3_simplification_0.3", trials=2,
        wrong_keys=2, h0_sequences=50, target=2e-4, bits=32, mrms_samples=3000, workers=1,
        progress=False, params=SMALL, methods=("cho-mean", "cho-variance"),
        given={"cho-mean": 0.05},
    )  # fmt: skip
    assert rep["failed_jobs"] == 0
    assert [r["attack"] for r in rep["rows"]] == ["table3_noise_0.1", "table3_simplification_0.3"]
    row = rep["rows"][0]["methods"]
    assert row["cho-mean"]["paper_eer"] == 9e-8 and row["cho-variance"]["paper_eer"] == 1e-10
    assert row["cho-mean"]["trials"] == 2 and 0 <= row["cho-mean"]["ber_mean"] <= 1
    assert rep["mrms"]["cho-mean"]["search_given"] and rep["mrms"]["cho-mean"]["strength"] == 0.05
    assert rep["mrms"]["cho-variance"]["search_converged"]
    assert json.loads((out / "table3.json").read_text())["target_mrms"] == 2e-4
    md = (out / "table3.md").read_text()
    assert "| Noise 0.1% | " in md and "(9e-8)" in md and "## Bit error rate" in md
    cache = json.loads((out / "strengths.json").read_text())
    assert len(cache) == 1  # the one search made (cho-variance), reused by a second run
    again = table3.run_table3(
        blob_file, out, attacks="table3_noise_0.1,table3_simplification_0.3", trials=2,
        wrong_keys=2, h0_sequences=50, target=2e-4, bits=32, mrms_samples=3000, workers=1,
        progress=False, params=SMALL, methods=("cho-mean", "cho-variance"),
        given={"cho-mean": 0.05},
    )  # fmt: skip
    assert again["rows"] == rep["rows"]


def test_table3_with_the_spheroidal_column(table3, blob_file, tmp_path):
    rep = table3.run_table3(
        blob_file, tmp_path / "t3s", attacks="table3_noise_0.1", trials=1, wrong_keys=2,
        h0_sequences=50, target=2e-4, bits=32, mrms_samples=3000, workers=1, progress=False,
        params=SMALL, given={"cho-mean": 0.05, "cho-variance": 0.05, "spheroidal": 0.01},
    )  # fmt: skip
    assert rep["methods"] == ["cho-mean", "cho-variance", "spheroidal"]
    sph = rep["rows"][0]["methods"]["spheroidal"]
    assert sph["trials"] == 1 and sph["paper_eer"] == 3e-12 and sph["h1_mean"] > 0.5
    assert rep["mrms"]["spheroidal"]["strength"] == 0.01
    assert rep["mrms"]["spheroidal"]["trial_median_mrms"] > 0
    assert "| jaxmark | 0.01 | given |" in (tmp_path / "t3s" / "table3.md").read_text()


def test_cho_liris_run_and_report(cho_liris, blob_file, tmp_path):
    out = tmp_path / "cl"
    rep = cho_liris.run_cho_liris(
        [blob_file], out, attacks="noise_0.1,simplification_50", trials=2, wrong_keys=2,
        h0_sequences=50, bits=32, mrms_samples=3000, workers=1, progress=False,
    )  # fmt: skip
    assert rep["failed_jobs"] == 0 and set(rep["methods"]) == {"cho-mean", "cho-variance"}
    cells = rep["methods"]["cho-mean"]["cells"]
    assert [c["attack"] for c in cells] == ["noise_0.1", "simplification_50"]
    assert all(c["trials"] == 2 and 0 <= c["ber_mean"] <= 1 for c in cells)
    assert rep["methods"]["cho-variance"]["n_bits"] == 32
    md = (out / "cho_liris.md").read_text()
    assert "## Method I (bin mean), 32 bits" in md and "| noise_0.1 | " in md
    assert json.loads((out / "cho_liris.json").read_text())["trials"] == 2
