"""Import-time configuration: float64 and the persistent compilation cache."""

import os
import subprocess
import sys

PROBE = (
    "import jax, jaxmark; print(jax.config.jax_enable_x64, jax.config.jax_compilation_cache_dir)"
)


def _probe(env_changes):
    env = {**os.environ, **env_changes}
    out = subprocess.run(
        [sys.executable, "-c", PROBE], env=env, capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0, out.stderr
    return out.stdout.split()


def test_cache_dir_from_environment(tmp_path):
    target = tmp_path / "xla"
    x64, path = _probe({"JAXMARK_CACHE_DIR": str(target)})
    assert x64 == "True"
    assert path == str(target) and target.is_dir()


def test_cache_can_be_turned_off(tmp_path):
    x64, path = _probe({"JAXMARK_CACHE_DIR": "off", "XDG_CACHE_HOME": str(tmp_path)})
    assert x64 == "True" and path == "None"
    assert not (tmp_path / "jaxmark").exists()


def test_cache_default_under_xdg_cache_home(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "JAXMARK_CACHE_DIR"}
    env["XDG_CACHE_HOME"] = str(tmp_path)
    out = subprocess.run(
        [sys.executable, "-c", PROBE], env=env, capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.split()[1] == str(tmp_path / "jaxmark" / "xla")
