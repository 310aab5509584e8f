"""benchmarks/bench_tables.py skips cleanly, with a reason, without the shared meshes."""

import importlib.util
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_tables.py"


def test_bench_tables_skips_without_shared_meshes(tmp_path, capsys):
    spec = importlib.util.spec_from_file_location("bench_tables", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert mod.main(["--shared", str(tmp_path / "absent"), "--out", str(tmp_path / "o")]) == 0
    assert "skipped" in capsys.readouterr().out
    assert not (tmp_path / "o").exists()
