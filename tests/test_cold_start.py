"""A new ``jaxmark`` process: the persistent cache never changes a result and never
makes a command fail; the lazy imports keep every public name; ``--timings``.

Timings themselves live in ``benchmarks/bench_cold_start.py``, not here.
"""

import json
import os
import subprocess
import sys

import pytest

import jaxmark
from jaxmark import Mesh, save_mesh
from jaxmark.cli import main
from jaxmark.mesh.procedural import bumpy_blob

SMALL = ["--patches", "3", "--n-high", "8"]
KEY = "cold start test"


@pytest.fixture(scope="module")
def mesh_file(tmp_path_factory):
    d = tmp_path_factory.mktemp("cold")
    v, f = bumpy_blob(3)
    path = d / "blob.obj"
    save_mesh(Mesh(vertices=v, faces=f), path)
    return path


def _jaxmark(args, cache, tmp_path):
    env = {k: v for k, v in os.environ.items() if not k.startswith("JAX_")}
    env["JAXMARK_CACHE_DIR"] = str(cache)
    env["XDG_CACHE_HOME"] = str(tmp_path / "xdg")  # never the user's cache
    out = subprocess.run(
        [sys.executable, "-m", "jaxmark", *args],
        env=env, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    return out


def test_detect_identical_with_and_without_the_cache(mesh_file, tmp_path):
    """Cache off, a first run that fills the cache, a run that reads it: the same D_L."""
    args = ["detect", str(mesh_file), "--key", KEY, "--json", *SMALL]
    off = _jaxmark(args, "off", tmp_path).stdout
    cache = tmp_path / "xla"
    first = _jaxmark([*args, "--timings"], cache, tmp_path)
    assert any(cache.iterdir()), "the first run wrote no kernel to the cache"
    warm = _jaxmark([*args, "--timings"], cache, tmp_path)
    assert first.stdout == off and warm.stdout == off
    assert "d_low" in json.loads(off)
    report = json.loads(warm.stderr.split("jaxmark timings: ", 1)[1].splitlines()[0])
    assert report["jax"]["cache_misses"] == 0
    # The kernels the first run compiled are read back whole (jaxmark.kernel_cache).
    assert any((tmp_path / "xla-executables").iterdir())
    assert report["jax"]["executables_loaded"] > 0


def test_executables_are_written_when_only_jaxs_cache_has_the_kernels(mesh_file, tmp_path):
    """With JAX's cache warm and the executables folder gone, a run writes whole
    executables again (an executable JAX's cache loaded would not serialize whole): the
    next run reads them, keeps them, and prints the same as a run with no cache."""
    args = ["detect", str(mesh_file), "--key", KEY, "--json", *SMALL, "--timings"]
    cache, exe = tmp_path / "xla", tmp_path / "xla-executables"
    want = _jaxmark(args, "off", tmp_path).stdout
    _jaxmark(args, cache, tmp_path)
    names = sorted(p.name for p in exe.iterdir())
    for p in exe.iterdir():
        p.unlink()
    again = _jaxmark(args, cache, tmp_path)
    assert sorted(p.name for p in exe.iterdir()) == names
    last = _jaxmark(args, cache, tmp_path)
    report = json.loads(last.stderr.split("jaxmark timings: ", 1)[1].splitlines()[0])
    assert report["jax"]["executables_loaded"] == len(names)
    assert sorted(p.name for p in exe.iterdir()) == names  # none failed its first call
    assert again.stdout == want and last.stdout == want


def test_embed_identical_with_and_without_the_cache(mesh_file, tmp_path):
    """The marked mesh written with the cache warm is the one written with it off, byte for byte."""
    outs = {}
    cache = tmp_path / "xla"
    for name, where in (("off", "off"), ("cold", cache), ("warm", cache)):
        out = tmp_path / f"marked-{name}.ply"
        _jaxmark(["embed", str(mesh_file), str(out), "--key", KEY, *SMALL], where, tmp_path)
        outs[name] = out.read_bytes()
    assert outs["cold"] == outs["off"] and outs["warm"] == outs["off"]


@pytest.mark.parametrize("kind", ["under a file", "read-only"])
def test_cli_works_when_the_cache_cannot_be_written(mesh_file, tmp_path, kind):
    """A cache folder that cannot be created or written never makes a command fail."""
    if kind == "under a file":
        blocker = tmp_path / "not-a-folder"
        blocker.write_text("x")
        cache = blocker / "xla"  # makedirs fails: a file is in the way
    else:
        if os.geteuid() == 0:
            pytest.skip("root writes to a read-only folder")
        cache = tmp_path / "ro"
        cache.mkdir()
        cache.chmod(0o500)
    args = ["detect", str(mesh_file), "--key", KEY, "--json", *SMALL]
    try:
        got = _jaxmark(args, cache, tmp_path)
    finally:
        if kind == "read-only":
            cache.chmod(0o700)
    assert got.stdout == _jaxmark(args, "off", tmp_path).stdout
    assert "Traceback" not in got.stderr
    if kind == "read-only":
        assert not any(cache.iterdir())


def test_every_public_name_resolves():
    for name in jaxmark.__all__:
        assert getattr(jaxmark, name) is not None, name
    assert set(jaxmark.__all__) <= set(dir(jaxmark))
    namespace = {}
    exec("from jaxmark import *", namespace)
    assert set(jaxmark.__all__) <= set(namespace)
    assert jaxmark.detect is jaxmark.scheme.watermark.detect
    with pytest.raises(AttributeError):
        jaxmark.no_such_name  # noqa: B018


def test_imports_stay_lazy():
    """``import jaxmark.cli`` loads neither the mesh reader nor the heavy optional parts."""
    code = (
        "import sys, jaxmark.cli; print(' '.join(sorted(m for m in sys.modules if m in "
        "{'trimesh', 'optax', 'matplotlib', 'jaxmark.tune', 'jaxmark.evaluate', "
        "'jaxmark.baselines', 'jaxmark.scheme.watermark', 'jaxmark.batch', 'nbformat'})))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
        env={**os.environ, "JAXMARK_CACHE_DIR": "off"},
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == []


def test_timings_line(mesh_file, capsys):
    assert main(["detect", str(mesh_file), "--key", KEY, *SMALL, "--timings"]) == 0
    err = capsys.readouterr().err
    line = [s for s in err.splitlines() if s.startswith("jaxmark timings: ")]
    assert len(line) == 1
    report = json.loads(line[0].split(": ", 1)[1])
    assert {"import", "load", "work", "output"} <= set(report["phases"])
    assert {"trace_s", "lower_s", "compile_s", "cache_read_s", "compiles"} <= set(report["jax"])
    assert main(["detect", str(mesh_file), "--key", KEY, *SMALL]) == 0
    assert "timings" not in capsys.readouterr().err
