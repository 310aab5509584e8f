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
