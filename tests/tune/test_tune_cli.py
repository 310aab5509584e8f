"""``jaxmark tune`` writes a TunedStrengths JSON."""

from jaxmark import Mesh, save_mesh
from jaxmark.cli import main
from jaxmark.tune import TunedStrengths

KEY = "tune test key"


def test_cli_tune_writes_json(blob, tmp_path, capsys):
    v, f = blob
    src = tmp_path / "blob.ply"
    save_mesh(Mesh(vertices=v, faces=f), src)
    out = tmp_path / "tuned.json"
    argv = ["tune", str(src), str(out), "--key", KEY, "--patches", "3", "--n-high", "8",
            "--steps", "2", "--attacks", "E_taubin_2", "--no-progress"]  # fmt: skip
    assert main(argv) == 0
    assert "tuned c_1..c_5" in capsys.readouterr().out
    tuned = TunedStrengths.load(out)
    assert tuned.n_high == 8 and len(tuned.info["history"]["objective"]) == 2
    # An existing output is not replaced without --overwrite.
    assert main(argv) == 2
    assert "exists" in capsys.readouterr().err
    assert main(["tune", str(src), str(tmp_path / "x.json"), "--key", KEY, "--attacks",
                 "H_simplification_0.2", "--no-progress"]) == 2  # fmt: skip


def test_cli_embed_and_detect_take_tuned_strengths(blob, tmp_path, capsys):
    import json

    import numpy as np

    from jaxmark import load_mesh

    v, f = blob
    src = tmp_path / "blob.ply"
    save_mesh(Mesh(vertices=v, faces=f), src)
    prof = tmp_path / "tuned.json"
    assert main(["tune", str(src), str(prof), "--key", KEY, "--patches", "3", "--n-high", "8",
                 "--steps", "1", "--attacks", "E_taubin_2", "--no-progress"]) == 0  # fmt: skip
    tuned = TunedStrengths.load(prof)
    marked = tmp_path / "marked.ply"
    assert main(["embed", str(src), str(marked), "--key", KEY, "--tuned", str(prof)]) == 0
    capsys.readouterr()
    assert main(["detect", str(marked), "--key", KEY, "--tuned", str(prof), "--json"]) == 0
    det = json.loads(capsys.readouterr().out)
    assert det["watermarked"] and det["n_patches"] == 3
    # The CLI used the tuned Params: the same mesh as the Python API gives with them.
    from jaxmark import embed

    ref = embed(load_mesh(src), KEY, tuned.params())
    assert np.array_equal(load_mesh(marked).vertices, ref.vertices)
    # Errors are one line naming the file.
    assert main(["embed", str(src), str(tmp_path / "m2.ply"), "--key", KEY,
                 "--tuned", str(tmp_path / "missing.json")]) == 2  # fmt: skip
    assert "missing.json: tuned-strengths file not found" in capsys.readouterr().err
    assert main(["embed", str(src), str(tmp_path / "m3.ply"), "--key", KEY,
                 "--tuned", str(prof), "--strength", "0.02"]) == 2  # fmt: skip
    assert "--tuned and --strength" in capsys.readouterr().err
