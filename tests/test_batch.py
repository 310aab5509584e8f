"""Many suspects in one process: ``jaxmark detect A B DIR ...`` and :func:`jaxmark.detect_many`."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

import jaxmark
from jaxmark import Mesh, Params, detect, detect_many, embed, load_mesh, save_mesh
from jaxmark.cli import main
from jaxmark.mesh.procedural import bumpy_blob

SMALL = ["--patches", "3", "--n-high", "8"]
PARAMS = Params(n_patches=3, n_high=8)
KEY = "batch secret"
DETECTION_FIELDS = set(jaxmark.Detection.__dataclass_fields__)


@pytest.fixture(scope="module")
def suspects(tmp_path_factory):
    """A marked mesh, two unmarked ones (one of another connectivity), garbage, a key file."""
    d = tmp_path_factory.mktemp("batch")
    v, f = bumpy_blob(4)
    plain = Mesh(vertices=v, faces=f)
    save_mesh(embed(plain, KEY, PARAMS), d / "marked.ply")
    save_mesh(plain, d / "plain.obj")
    v2, f2 = bumpy_blob(3, seed=1)
    save_mesh(Mesh(vertices=v2, faces=f2), d / "other.off")
    (d / "garbage.obj").write_text("this is not\na mesh {at all}\n")
    keyfile = d / "key.txt"
    keyfile.write_text(KEY + "\n")
    return d, keyfile


def _lines(text):
    return [json.loads(line) for line in text.splitlines()]


def test_several_suspects_one_line_each_errors_do_not_stop(suspects, capsys):
    d, keyfile = suspects
    paths = [d / "garbage.obj", d / "marked.ply", d / "missing.obj", d / "plain.obj"]
    capsys.readouterr()
    assert main(["detect", *map(str, paths), "--key-file", str(keyfile), *SMALL]) == 2
    captured = capsys.readouterr()
    rows = _lines(captured.out)
    assert [r["path"] for r in rows] == [str(p) for p in paths]
    bad, marked, missing, plain = rows
    for row in (bad, missing):
        assert set(row) == {"path", "error"} and row["error"] and "\n" not in row["error"]
    assert "missing.obj" in missing["error"]
    assert set(marked) == {"path"} | DETECTION_FIELDS
    assert marked["watermarked"] is True and marked["d_low"] > 0.99
    assert plain["watermarked"] is False
    err = captured.err.strip()
    assert "2 of 4" in err and "\n" not in err
    assert KEY not in captured.out + captured.err


def test_folder_sorted_not_recursive(suspects, tmp_path, capsys):
    d, keyfile = suspects
    folder = tmp_path / "suspects"
    (folder / "sub").mkdir(parents=True)
    for name, new in [("plain.obj", "b.OBJ"), ("marked.ply", "a.ply"), ("other.off", "c.off")]:
        (folder / new).write_bytes((d / name).read_bytes())
    (folder / "sub" / "d.ply").write_bytes((d / "marked.ply").read_bytes())
    (folder / "notes.txt").write_text("not a suspect")
    capsys.readouterr()
    # a folder and a file after it, all analysable: exit 0
    argv = ["detect", str(folder), str(d / "marked.ply"), "--key-file", str(keyfile), *SMALL]
    assert main(argv) == 0
    captured = capsys.readouterr()
    rows = _lines(captured.out)
    names = [Path(r["path"]).name for r in rows]
    assert names == ["a.ply", "b.OBJ", "c.off", "marked.ply"]
    assert [r["watermarked"] for r in rows] == [True, False, False, True]
    assert captured.err == ""
    # a folder alone is a batch too; an empty one is reported as an error line
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(["detect", str(empty), "--key-file", str(keyfile), *SMALL]) == 2
    (row,) = _lines(capsys.readouterr().out)
    assert row["path"] == str(empty) and "no mesh files" in row["error"]


def test_one_input_unchanged(suspects, capsys):
    d, keyfile = suspects
    marked = d / "marked.ply"
    expected = detect(load_mesh(marked), KEY, PARAMS)
    capsys.readouterr()
    assert main(["detect", str(marked), "--key-file", str(keyfile), "--json", *SMALL]) == 0
    assert capsys.readouterr().out == json.dumps(expected.as_dict()) + "\n"
    assert main(["detect", str(marked), "--key-file", str(keyfile), *SMALL]) == 0
    out = capsys.readouterr().out
    assert out.startswith("WATERMARKED: D_L=") and out.count("\n") == 1
    # a single bad file keeps today's one-line error on stderr, nothing on stdout
    assert main(["detect", str(d / "garbage.obj"), "--key-file", str(keyfile)]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err.startswith("jaxmark: ")


def test_detect_many_matches_detect(suspects):
    d, _ = suspects
    rows = list(detect_many([d / "marked.ply", d / "other.off"], KEY, PARAMS))
    for row, name in zip(rows, ["marked.ply", "other.off"], strict=True):
        one = detect(load_mesh(d / name), KEY, PARAMS).as_dict()
        assert {k: v for k, v in row.items() if k != "path"} == one
    # one path, not in a list, is one suspect
    (row,) = detect_many(str(d / "garbage.obj"), KEY, PARAMS)
    assert row["path"] == str(d / "garbage.obj") and "error" in row
    # the key and the parameters are checked before any file is read
    with pytest.raises(ValueError):
        detect_many([d / "marked.ply"], "", PARAMS)
    with pytest.raises(TypeError):
        detect_many([d / "marked.ply"], KEY, {"n_patches": 3})


def test_python_m_jaxmark_bad_files_exit_2(suspects):
    d, keyfile = suspects
    out = subprocess.run(
        [sys.executable, "-m", "jaxmark", "detect", str(d / "garbage.obj"), str(d / "nope.ply"),
         "--key-file", str(keyfile)],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert out.returncode == 2, out.stderr
    rows = _lines(out.stdout)
    assert [Path(r["path"]).name for r in rows] == ["garbage.obj", "nope.ply"]
    assert all("error" in r for r in rows)
