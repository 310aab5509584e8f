"""Layout of Tables I and II, the paper's figures beside ours, and number formatting."""

import re
from pathlib import Path

import pytest

from jaxmark.evaluate.tables import (
    PAPER_ATTACK_LABELS,
    PAPER_TABLE_I,
    PAPER_TABLE_II,
    format_log10,
    format_value,
    mesh_order,
    paper_letter,
    table_one,
    table_two,
)
from jaxmark.evaluate.trials import resolve_attacks

README = Path(__file__).resolve().parents[3] / "shared" / "meshes" / "README.md"


@pytest.mark.parametrize(
    "log10, text",
    [(-34.5, "3.2e-35"), (-400.0, "1.0e-400"), (-2.0, "1.0e-2"), (-0.30103, "5.0e-1"),
     (-3.005, "9.9e-4"), (-3.0017, "1.0e-3"), (-2.99999, "1.0e-3"), (None, "n/a"),
     (float("-inf"), "0")],
)  # fmt: skip
def test_format_log10(log10, text):
    assert format_log10(log10) == text


def test_format_value():
    assert format_value(1.6e-4) == "1.6e-4" and format_value(0.0) == "0"


def test_paper_letters_and_mesh_order():
    names = resolve_attacks("paper")
    assert [paper_letter(n) for n in names] == list("ABCDEFGHIJK")
    assert paper_letter("noise_0.3") is None and paper_letter("similarity") is None
    assert mesh_order(["blob", "fandisk", "horse"]) == ["horse", "fandisk", "blob"]


def _cell(mesh, attack, log10_full, log10_batch, failed=0, trials=2):
    h0 = {"log10_eer": log10_full}
    return {
        "mesh": mesh, "attack": attack, "trials": trials,
        "h1": {"n_failed": failed},
        "h0": {"full": h0, "keys": h0, "unmarked": h0, "batch": {"log10_eer": log10_batch}},
    }  # fmt: skip


def test_table_one_layout():
    summary = {"cells": [
        _cell("fandisk", "A_similarity", -30.0, -31.0),
        _cell("fandisk", "B_noise_0.3", -4.2, -4.5, failed=1),
        _cell("bunny", "A_similarity", -20.0, -21.0),
        _cell("bunny", "B_noise_0.3", None, None, trials=0),
        _cell("blob", "A_similarity", -10.0, -11.0),
        _cell("blob", "B_noise_0.3", -1.0, -1.1),
    ]}  # fmt: skip
    lines = table_one(summary, "full").splitlines()
    assert lines[0] == "| attack | Bunny | Fandisk | blob |"  # paper order, then the others
    assert lines[1] == "|---|---|---|---|"
    assert lines[2] == "| A. similarity only | 1.0e-20 (1e-29) | 1.0e-30 (1e-21) | 1.0e-10 (—) |"
    # a cell without a complete trial is a dash; failed H1 detections are flagged
    assert lines[3] == "| B. noise 0.3% | — (3e-13) | 6.3e-5† (5.1e-5) | 1.0e-1 (—) |"
    batch = table_one(summary, "batch").splitlines()
    assert batch[2].split(" | ")[2] == "1.0e-31 (1e-21)"


def test_table_two_layout():
    summary = {"embeddings": [
        {"mesh": m, "strength": c, "n": 3, "median_mrms": v}
        for c, v in ((0.003, 5e-5), (0.006, 1e-4), (0.01, 2e-4))
        for m in ("fandisk", "horse")
    ]}  # fmt: skip
    lines = table_two(summary).splitlines()
    assert lines[0] == "| c_nm | Horse | Fandisk |"
    assert lines[2] == "| 0.003 | 5.0e-5 (6.5e-5) | 5.0e-5 (5.7e-5) |"
    assert lines[4] == "| 0.01 | 2.0e-4 (0.00022) | 2.0e-4 (0.00019) |"


def _readme_tables():
    if not README.exists():
        pytest.skip(f"{README} not available (../shared/meshes is absent)")
    rows = {}
    for line in README.read_text().splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 5 and re.match(r"^([A-K]\.|0\.0)", cells[0]):
            rows[cells[0]] = [float(x) for x in cells[1:]]
    return rows


def test_paper_constants_match_the_readme():
    rows = _readme_tables()
    order = ("horse", "igea", "bunny", "fandisk")
    for letter, label in PAPER_ATTACK_LABELS.items():
        readme_label = next(k for k in rows if k.startswith(letter + "."))
        assert rows[readme_label] == [PAPER_TABLE_I[letter][m] for m in order], label
    for c, row in PAPER_TABLE_II.items():
        assert rows[f"{c:g}"] == [row[m] for m in order]
