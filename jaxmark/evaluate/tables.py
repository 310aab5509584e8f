"""Markdown tables laid out as the paper's Tables I and II, with its figures beside ours.

Konstantinides et al., IEEE TMM 2009, Section V, c_nm = 0.01, K = 7, N_L = 5,
N_H = 12 (the figures as the paper prints them, in :data:`PAPER_TABLE_I` and
:data:`PAPER_TABLE_II`):

* Table I: the equal error rate of the low-frequency detector D_L, attack
  (rows A..K) by mesh (columns Horse, Igea, Bunny, Fandisk);
* Table II: the median MRMS (Metro) of 20 embeddings at c_nm = 0.003, 0.006
  and 0.01.

Each cell reads ``ours (paper)``; ``—`` where there is no figure (an attack or
mesh the paper did not report, or no complete trial yet). Probabilities are
formatted from their log10, so an EER of 1e-400 prints as ``1.0e-400`` and is
never rounded to 0.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

__all__ = [
    "METHOD_LABELS",
    "PAPER_ATTACK_LABELS",
    "TABLE3_LABELS",
    "PAPER_MESHES",
    "PAPER_TABLE_I",
    "PAPER_TABLE_II",
    "PAPER_TABLE_III",
    "attack_label",
    "baseline_mrms_table",
    "ber_table",
    "details_table",
    "format_log10",
    "format_value",
    "mesh_heading",
    "mesh_order",
    "paper_letter",
    "table_one",
    "table_two",
    "timing_table",
]

#: Column order and headings of the paper's tables (mesh file stems, lower case).
PAPER_MESHES = {"horse": "Horse", "igea": "Igea", "bunny": "Bunny", "fandisk": "Fandisk"}

#: Table I's row labels.
PAPER_ATTACK_LABELS = {
    "A": "A. similarity only",
    "B": "B. noise 0.3%",
    "C": "C. noise 0.7%",
    "D": "D. noise 0.9%",
    "E": "E. Taubin 2 it.",
    "F": "F. Taubin 5 it.",
    "G": "G. Taubin 12 it.",
    "H": "H. simplification 0.2",
    "I": "I. simplification 0.6",
    "J": "J. H + B",
    "K": "K. H + E",
}

#: Row labels of the paper's Table III attacks (``jaxmark.evaluate.trials.TABLE3_ATTACKS``).
TABLE3_LABELS = {
    "table3_simplification_0.3": "Simpl. 0.3",
    "table3_simplification_0.5": "Simpl. 0.5",
    "table3_simplification_0.7": "Simpl. 0.7",
    "table3_noise_0.1": "Noise 0.1%",
    "table3_noise_0.2": "Noise 0.2%",
    "table3_noise_0.3": "Noise 0.3%",
}

#: How the methods are named in the tables.
METHOD_LABELS = {
    "spheroidal": "jaxmark (oblate spheroidal harmonics)",
    "cho-mean": "Cho et al. 2007, Method I (bin mean)",
    "cho-variance": "Cho et al. 2007, Method II (bin variance)",
}

#: Table I: EER of D_L, by attack letter and mesh.
PAPER_TABLE_I = {
    "A": {"horse": 1e-31, "igea": 1e-35, "bunny": 1e-29, "fandisk": 1e-21},
    "B": {"horse": 2e-15, "igea": 2e-13, "bunny": 3e-13, "fandisk": 5.1e-5},
    "C": {"horse": 3.0e-9, "igea": 1.4e-6, "bunny": 2.3e-5, "fandisk": 2.07e-2},
    "D": {"horse": 1.1e-5, "igea": 1.2e-3, "bunny": 8.0e-4, "fandisk": 3.64e-2},
    "E": {"horse": 7.9e-8, "igea": 1.7e-7, "bunny": 3.8e-5, "fandisk": 9.73e-2},
    "F": {"horse": 1.2e-5, "igea": 7.1e-3, "bunny": 2.67e-2, "fandisk": 4.39e-1},
    "G": {"horse": 4.21e-2, "igea": 4.26e-2, "bunny": 1.01e-1, "fandisk": 4.92e-1},
    "H": {"horse": 2e-19, "igea": 4e-22, "bunny": 7e-16, "fandisk": 8e-17},
    "I": {"horse": 7e-17, "igea": 6e-13, "bunny": 3e-10, "fandisk": 7.1e-7},
    "J": {"horse": 3e-13, "igea": 2e-12, "bunny": 8.1e-9, "fandisk": 4.2e-3},
    "K": {"horse": 5.2e-8, "igea": 9.9e-6, "bunny": 2.77e-5, "fandisk": 3.1e-2},
}

#: Table II: median MRMS of 20 embeddings, by strength c_nm and mesh.
PAPER_TABLE_II = {
    0.003: {"horse": 6.5e-5, "igea": 1.8e-5, "bunny": 3.2e-5, "fandisk": 5.7e-5},
    0.006: {"horse": 1.2e-4, "igea": 2.7e-5, "bunny": 5.9e-5, "fandisk": 1.1e-4},
    0.01: {"horse": 2.2e-4, "igea": 5e-5, "bunny": 1.3e-4, "fandisk": 1.9e-4},
}

#: Table III (bunny, MRMS held at 0.41e-4): EER of Cho et al.'s Methods I and II (figures
#: the paper copies from Cho et al. 2007) and of the paper's scheme, by attack.
PAPER_TABLE_III = {
    "table3_simplification_0.3": {"cho-mean": 1e-7, "cho-variance": 9e-13, "spheroidal": 2e-15},
    "table3_simplification_0.5": {"cho-mean": 7e-5, "cho-variance": 3e-12, "spheroidal": 5e-13},
    "table3_simplification_0.7": {"cho-mean": 3e-2, "cho-variance": 4e-8, "spheroidal": 7e-8},
    "table3_noise_0.1": {"cho-mean": 9e-8, "cho-variance": 1e-10, "spheroidal": 3e-12},
    "table3_noise_0.2": {"cho-mean": 4e-4, "cho-variance": 2e-7, "spheroidal": 1e-8},
    "table3_noise_0.3": {"cho-mean": 4e-2, "cho-variance": 2e-2, "spheroidal": 8.3e-4},
}

DASH = "—"


def format_log10(log10: float | None, digits: int = 2) -> str:
    """``10**log10`` as ``"3.1e-35"`` (``digits`` significant), from the log: no underflow.

    None or NaN gives ``"n/a"``; -inf gives ``"0"``.
    """
    if log10 is None or (isinstance(log10, float) and math.isnan(log10)):
        return "n/a"
    if log10 == -math.inf:
        return "0"
    e = math.floor(log10)
    m = round(10.0 ** (log10 - e), digits - 1)
    if m >= 10.0:
        m, e = m / 10.0, e + 1
    return f"{m:.{digits - 1}f}e{e}"


def format_value(x: float | None, digits: int = 2) -> str:
    """A positive number as :func:`format_log10` prints it; 0 as ``"0"``."""
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "n/a"
    if x == 0:
        return "0"
    return format_log10(math.log10(x), digits)


def _paper(x: float | None) -> str:
    return DASH if x is None else f"{x:g}".replace("e-0", "e-")


def paper_letter(attack: str) -> str | None:
    """The Table I letter of a paper preset name (``"B_noise_0.3"`` -> ``"B"``), else None."""
    head = attack.split("_", 1)[0]
    return head if head in PAPER_ATTACK_LABELS and attack.startswith(head + "_") else None


def mesh_order(meshes: Sequence[str]) -> list[str]:
    """The paper's meshes first, in its column order, then the others as given."""
    known = [m for m in PAPER_MESHES if m in meshes]
    return known + [m for m in meshes if m not in PAPER_MESHES]


def mesh_heading(mesh: str) -> str:
    """A mesh's column heading: the paper's name of it, else its file stem."""
    return PAPER_MESHES.get(mesh, mesh)


def attack_label(attack: str) -> str:
    """An attack's row label: the paper's (Tables I and III), else its preset name."""
    letter = paper_letter(attack)
    return PAPER_ATTACK_LABELS[letter] if letter else TABLE3_LABELS.get(attack, attack)


def _cells(summary: dict) -> dict:
    return {(c["mesh"], c["attack"]): c for c in summary["cells"]}


def _header(corner: str, meshes: Sequence[str]) -> list[str]:
    """The heading rows of a table with one column per mesh."""
    return [
        f"| {corner} | " + " | ".join(mesh_heading(m) for m in meshes) + " |",
        "|---|" + "---|" * len(meshes),
    ]


def _mesh_table(corner: str, meshes: Sequence[str], keys, label, cell) -> str:
    """A Markdown table of one row per key (headed ``label(key)``) and one column per
    mesh (``cell(mesh, key)``), under :func:`_header`."""
    lines = _header(corner, meshes)
    for k in keys:
        lines.append("| " + " | ".join([label(k)] + [cell(m, k) for m in meshes]) + " |")
    return "\n".join(lines)


def table_one(summary: dict, h0: str = "full", paper: bool = True) -> str:
    """Table I: Gaussian-fit EER of D_L per attack (rows) and mesh (columns).

    ``h0``: which H0 sample (``"full"``, ``"keys"``, ``"unmarked"`` or
    ``"batch"``, see :mod:`jaxmark.evaluate.summary`). A cell is
    ``ours (paper)`` (``ours`` alone without ``paper``: the paper's Table I
    figures are of its own scheme, not of a baseline); a dagger marks a cell
    where some H1 detections failed (D = NaN, left out of the fit; see the
    details table).
    """
    cells = _cells(summary)
    meshes = mesh_order(list(dict.fromkeys(c["mesh"] for c in summary["cells"])))
    attacks = list(dict.fromkeys(c["attack"] for c in summary["cells"]))

    def cell(m, a):
        c = cells.get((m, a))
        letter = paper_letter(a)
        fig = PAPER_TABLE_I[letter].get(m) if letter else None
        if c is None or c["trials"] == 0:
            ours = DASH
        else:
            ours = format_log10(c["h0"][h0]["log10_eer"])
            if c["h1"]["n_failed"]:
                ours += "†"
        return f"{ours} ({_paper(fig)})" if paper else ours

    return _mesh_table("attack", meshes, attacks, attack_label, cell)


def table_two(summary: dict) -> str:
    """Table II: median MRMS of the embeddings per strength (rows) and mesh (columns)."""
    emb = summary["embeddings"]
    meshes = mesh_order(list(dict.fromkeys(e["mesh"] for e in emb)))
    strengths = list(dict.fromkeys(e["strength"] for e in emb))
    index = {(e["mesh"], e["strength"]): e for e in emb}

    def cell(m, c):
        paper_row = next((v for k, v in PAPER_TABLE_II.items() if math.isclose(k, c)), {})
        e = index.get((m, c))
        ours = DASH if e is None or not e["n"] else format_value(e["median_mrms"])
        return f"{ours} ({_paper(paper_row.get(m))})"

    return _mesh_table("c_nm", meshes, strengths, lambda c: f"{c:g}", cell)


def ber_table(cells: list) -> str:
    """Mean bit error rate of the H1 detections (over the trials) per attack (rows) and
    mesh (columns), the largest in brackets; cells of a multi-bit method (``"ber"``)."""
    index = {(c["mesh"], c["attack"]): c for c in cells}
    meshes = mesh_order(list(dict.fromkeys(c["mesh"] for c in cells)))
    attacks = list(dict.fromkeys(c["attack"] for c in cells))

    def cell(m, a):
        c = index.get((m, a))
        b = None if c is None or not c["trials"] else c.get("ber")
        if b is None or b["mean"] is None:
            return DASH
        failed = f", {b['n_failed']} failed" if b["n_failed"] else ""
        return f"{b['mean']:.4f} (max {b['max']:.4f}{failed})"

    return _mesh_table("attack", meshes, attacks, attack_label, cell)


def baseline_mrms_table(embeddings: list) -> str:
    """Median (min - max) MRMS of a baseline's embeddings per alpha (rows) and mesh."""
    meshes = mesh_order(list(dict.fromkeys(e["mesh"] for e in embeddings)))
    alphas = list(dict.fromkeys(e["strength"] for e in embeddings))
    index = {(e["mesh"], e["strength"]): e for e in embeddings}

    def cell(m, a):
        e = index.get((m, a))
        if e is None or not e["n"]:
            return DASH
        return (
            f"{format_value(e['median_mrms'])} ({format_value(e['min_mrms'])} - "
            f"{format_value(e['max_mrms'])}, n = {e['n']})"
        )

    return _mesh_table("alpha", meshes, alphas, lambda a: f"{a:g}", cell)


def _pm(mean, std) -> str:
    if mean is None:
        return "n/a"
    return f"{mean:.4f}" + ("" if std is None else f" ± {std:.4f}")


def details_table(summary: dict) -> str:
    """Per cell: the samples' sizes and moments, both EERs (Gaussian fit / empirical)
    for both H0, and the analytic Pfa against the measured rate: the share of H0
    detections whose stated Pfa is <= 0.1 and <= 0.01 (the model says 0.1, 0.01)."""
    head = (
        "| mesh | attack | trials | H1 D_L (failed) | H0 keys+unmarked D_L (n) "
        "| EER fit / empirical | H0 batch D_L (n) | EER fit / empirical "
        "| share at stated Pfa <= 0.1, 0.01: keys; batch |"
    )
    lines = [head, "|---|---|---|---|---|---|---|---|---|"]

    def cal(s):
        rows = [x for x in s["pfa_calibration"] if x["alpha"] in (0.1, 0.01)]
        return ", ".join("n/a" if x["measured"] is None else f"{x['measured']:.3g}" for x in rows)

    def eers(s):
        emp = "n/a" if s["empirical_eer"] is None else f"{s['empirical_eer']:.3g}"
        return f"{format_log10(s['log10_eer'])} / {emp}"

    for c in summary["cells"]:
        h1, f, b = c["h1"], c["h0"]["full"], c["h0"]["batch"]
        lines.append(
            f"| {mesh_heading(c['mesh'])} | {attack_label(c['attack'])} | {c['trials']} "
            f"| {_pm(h1['mean'], h1['std'])} ({h1['n_failed']}) "
            f"| {_pm(f['mean'], f['std'])} ({f['n']}) | {eers(f)} "
            f"| {_pm(b['mean'], b['std'])} ({b['n']}) | {eers(b)} "
            f"| {cal(c['h0']['keys'])}; {cal(b)} |"
        )
    return "\n".join(lines)


def timing_table(timings: dict) -> str:
    """Median seconds per mesh: embedding, and one attack trial with its parts."""
    keys = [
        ("embed_main_s", "embed"),
        ("mrms_s", "MRMS"),
        ("attack_s", "attack"),
        ("prepare_s", "prepare"),
        ("detect_s", "right-key detect"),
        ("wrong_key_s", "one wrong key"),
        ("batch_s", "batch H0"),
        ("unmarked_s", "unmarked detect"),
        ("attack_trial_s", "attack trial total"),
    ]
    meshes = mesh_order(list(timings))
    lines = _header("seconds (median)", meshes)
    for k, label in keys:
        vals = [timings[m].get(k) for m in meshes]
        lines.append(
            f"| {label} | " + " | ".join("n/a" if v is None else f"{v:.2f}" for v in vals) + " |"
        )
    return "\n".join(lines)
