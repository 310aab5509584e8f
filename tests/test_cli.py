"""The command line: embed, detect, attack, errors."""

import json

import pytest

from jaxmark import Mesh, save_mesh
from jaxmark.cli import main
from jaxmark.mesh.procedural import bumpy_blob

SMALL = ["--patches", "3", "--n-high", "8"]


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("cli")
    v, f = bumpy_blob(4)
    src = d / "in.obj"
    save_mesh(Mesh(vertices=v, faces=f), src)
    keyfile = d / "key.txt"
    keyfile.write_text("cli secret\n")
    out = d / "out.ply"
    assert main(["embed", str(src), str(out), "--key-file", str(keyfile), *SMALL]) == 0
    return d, src, out, keyfile


def test_embed_then_detect_json(files, capsys, monkeypatch):
    d, src, out, keyfile = files
    capsys.readouterr()
    monkeypatch.setenv("JAXMARK_KEY", "cli secret")
    assert main(["detect", str(out), "--json", *SMALL]) == 0
    det = json.loads(capsys.readouterr().out)
    assert det["watermarked"] is True and det["d_low"] > 0.99
    assert set(det) >= {"d_low", "d_high", "pfa_low", "pfa_high", "watermarked"}
    assert main(["detect", str(src), "--key", "cli secret", "--json", *SMALL]) == 0
    assert json.loads(capsys.readouterr().out)["watermarked"] is False


def test_embed_no_high_band(files, capsys):
    """--no-high-band reaches the embedder: D_L detected, D_H left at chance."""
    d, src, out, keyfile = files
    low = d / "low.ply"
    argv = ["--key-file", str(keyfile), *SMALL]
    assert main(["embed", str(src), str(low), *argv, "--no-high-band"]) == 0
    capsys.readouterr()
    assert main(["detect", str(low), "--json", *argv]) == 0
    det = json.loads(capsys.readouterr().out)
    assert det["watermarked"] is True and det["d_low"] > 0.99 and det["d_high"] < 0.9


def test_embed_compensation(files, capsys):
    """--compensation reaches the embedder: the loop stops at the targets' own D_L,
    below 1 by about (1 - alpha) / 2, and the mark is detected."""
    d, src, out, keyfile = files
    dc = d / "dc.ply"
    argv = ["--key-file", str(keyfile), *SMALL]
    assert main(["embed", str(src), str(dc), *argv, "--compensation", "0.8"]) == 0
    capsys.readouterr()
    assert main(["detect", str(dc), "--json", *argv]) == 0
    det = json.loads(capsys.readouterr().out)
    assert det["watermarked"] is True and 0.8 < det["d_low"] < 0.97


def test_detect_layout_forks(files, capsys):
    """--layout-forks reaches the detector (surface analysis): the JSON names the
    layouts tried, and the marked file is found; with the smoothed analysis it is
    refused in one line."""
    d, src, out, keyfile = files
    marked = d / "surface.ply"
    argv = ["--key-file", str(keyfile), *SMALL, "--analysis", "surface"]
    assert main(["embed", str(src), str(marked), *argv]) == 0
    capsys.readouterr()
    assert main(["detect", str(marked), "--json", *argv, "--layout-forks", "3"]) == 0
    det = json.loads(capsys.readouterr().out)
    assert det["watermarked"] is True and 1 <= det["n_layouts"] <= 4
    assert main(["detect", str(out), "--key-file", str(keyfile), "--layout-forks", "3"]) == 2
    assert "layout_forks" in capsys.readouterr().err


def test_key_never_printed(files, capsys):
    d, src, out, keyfile = files
    main(["detect", str(out), "--key-file", str(keyfile), *SMALL])
    captured = capsys.readouterr()
    assert "cli secret" not in captured.out + captured.err


def test_attack_command(files, capsys):
    d, src, out, keyfile = files
    dst = d / "noisy.ply"
    assert main(["attack", str(out), str(dst), "uniform_noise", "--param", "percent=0.1",
                 "--seed", "3"]) == 0  # fmt: skip
    assert dst.exists()
    # the presets of jaxmark.attacks, Table III's included
    dst3 = d / "simplified.ply"
    assert main(["attack", str(out), str(dst3), "table3_simplification_0.5", "--seed", "0"]) == 0
    assert "table3_simplification_0.5 -> " in capsys.readouterr().out
    assert main(["attack", str(out), str(d / "x.ply"), "no_such_attack", "--seed", "0"]) == 2
    err = capsys.readouterr().err
    assert "unknown attack 'no_such_attack'" in err and "table3_noise_0.1" in err


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["detect", "missing.obj", "--key", "k"], "missing.obj"),
        (["embed", "IN", "OUT"], "no key"),
    ],
)
def test_errors_are_one_line_exit_2(argv, needle, capsys, monkeypatch):
    monkeypatch.delenv("JAXMARK_KEY", raising=False)
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and "\n" not in err


def test_embed_refuses_to_overwrite(files, capsys):
    d, src, out, keyfile = files
    before = out.read_bytes()
    assert main(["embed", str(src), str(out), "--key", "x", *SMALL]) == 2
    assert "exists" in capsys.readouterr().err
    assert out.read_bytes() == before


def test_process_exit_status_and_output_survive_the_fast_exit(files, tmp_path):
    """``python -m jaxmark`` ends without the interpreter's teardown (:func:`jaxmark.cli.run`):
    its exit status is still main's (0, and 2 with one line on stderr for a bad input), and
    its output reaches a pipe in full."""
    import os
    import subprocess
    import sys

    d, src, out, keyfile = files
    env = {k: v for k, v in os.environ.items() if not k.startswith("JAX_")}
    env["JAXMARK_CACHE_DIR"] = "off"

    def jaxmark(*args):
        return subprocess.run(
            [sys.executable, "-m", "jaxmark", *args],
            env=env, capture_output=True, text=True, timeout=600,
        )  # fmt: skip

    ok = jaxmark("detect", str(out), "--key-file", str(keyfile), "--json", *SMALL)
    assert ok.returncode == 0, ok.stderr
    assert json.loads(ok.stdout)["watermarked"] is True
    bad = jaxmark("detect", str(tmp_path / "missing.obj"), "--key", "k")
    assert bad.returncode == 2
    assert bad.stdout == "" and len(bad.stderr.strip().splitlines()) == 1
    assert "missing.obj" in bad.stderr
