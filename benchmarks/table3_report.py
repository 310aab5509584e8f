"""The report of ``bench_table3.py``: Table III as ``table3.json`` and ``table3.md``.

From the harness's summary of a run, per attack and method: the Gaussian-fit EER with
both H0 samples, the BER for Cho's methods, the paper's figure beside ours, and the
MRMS reached by the strength search and by the trials' embeddings.
"""

from __future__ import annotations

from pathlib import Path

from _report import write_report

__all__ = ["NAMES", "report_markdown", "table3_report", "write_outputs"]


def table3_report(summary: dict, config, strengths: dict, target: float) -> dict:
    """Rows (attack) x methods: EER (log10, both H0), BER, the paper's figure; MRMS."""
    from jaxmark.evaluate.tables import PAPER_TABLE_III, TABLE3_LABELS

    def cells(m):
        return summary["cells"] if m == "spheroidal" else summary["methods"][m]["cells"]

    def embeddings(m):
        return summary["embeddings"] if m == "spheroidal" else summary["methods"][m]["embeddings"]

    rows = []
    for a in config.attacks:
        row = {"attack": a, "label": TABLE3_LABELS.get(a, a), "methods": {}}
        for m in config.methods:
            cell = next((c for c in cells(m) if c["attack"] == a), None)
            entry = {"paper_eer": PAPER_TABLE_III.get(a, {}).get(m), "trials": 0}
            if cell is not None:
                entry.update(
                    trials=cell["trials"],
                    log10_eer=cell["h0"]["full"]["log10_eer"],
                    log10_eer_batch=cell["h0"]["batch"]["log10_eer"],
                    empirical_eer=cell["h0"]["full"]["empirical_eer"],
                    h1_mean=cell["h1"]["mean"],
                    h1_failed=cell["h1"]["n_failed"],
                )
                if "ber" in cell:
                    entry.update(ber_mean=cell["ber"]["mean"], ber_max=cell["ber"]["max"])
            row["methods"][m] = entry
        rows.append(row)
    mrms = {}
    for m in config.methods:
        e = embeddings(m)
        s = strengths.get(m, {})
        mrms[m] = {
            "strength": s.get("strength"),
            "search_mrms": s.get("mrms"),
            "search_converged": s.get("converged"),
            "search_given": bool(s.get("given")),
            "trial_median_mrms": e[0]["median_mrms"] if e else None,
            "trial_min_mrms": e[0]["min_mrms"] if e else None,
            "trial_max_mrms": e[0]["max_mrms"] if e else None,
        }
    return {
        "target_mrms": target,
        "methods": list(config.methods),
        "rows": rows,
        "mrms": mrms,
        "strength_search": strengths,
    }


NAMES = {"cho-mean": "Cho I", "cho-variance": "Cho II", "spheroidal": "jaxmark"}


def _fmt_paper(x) -> str:
    return "—" if x is None else f"{x:g}".replace("e-0", "e-")


def report_markdown(report: dict) -> str:
    """``table3.md``: the table (ours (paper)), the BER, the MRMS reached, the settings."""
    from jaxmark.evaluate.tables import format_log10, format_value

    ms = report["methods"]
    lines = [
        "# Table III: Cho et al. 2007 Methods I and II and jaxmark at equal MRMS",
        "",
        f"Mesh {Path(report.get('mesh', '?')).name} ({report.get('n_vertices', '?')} vertices), "
        f"target MRMS {report['target_mrms']:g}; {report.get('trials')} trials (keys) a cell, "
        f"H0 per trial {report.get('wrong_keys')} wrong keys + the unmarked mesh, and "
        f"{report.get('h0_sequences')} random sequences (payloads) against the right key; "
        f"Cho at {report.get('bits')} bits. Run seed {report.get('seed')}, "
        f"{report.get('seconds')} s, {report.get('failed_jobs')} failed jobs.",
        "",
        "## EER, H0 = wrong keys + unmarked mesh: ours (paper)",
        "",
        "| attack | " + " | ".join(NAMES.get(m, m) for m in ms) + " |",
        "|---|" + "---|" * len(ms),
    ]
    for r in report["rows"]:
        cells = []
        for m in ms:
            e = r["methods"][m]
            ours = format_log10(e.get("log10_eer")) if e["trials"] else "—"
            cells.append(f"{ours} ({_fmt_paper(e['paper_eer'])})")
        lines.append(f"| {r['label']} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "## EER, H0 = random sequences (payloads) against the right key",
        "",
        "| attack | " + " | ".join(NAMES.get(m, m) for m in ms) + " |",
        "|---|" + "---|" * len(ms),
    ]
    for r in report["rows"]:
        cells = [
            format_log10(r["methods"][m].get("log10_eer_batch"))
            if r["methods"][m]["trials"]
            else "—"
            for m in ms
        ]
        lines.append(f"| {r['label']} | " + " | ".join(cells) + " |")
    cho = [m for m in ms if m != "spheroidal"]
    if cho:
        lines += [
            "",
            "## Bit error rate (mean over the trials, max)",
            "",
            "| attack | " + " | ".join(NAMES.get(m, m) for m in cho) + " |",
            "|---|" + "---|" * len(cho),
        ]
        for r in report["rows"]:
            cells = []
            for m in cho:
                e = r["methods"][m]
                b = e.get("ber_mean")
                cells.append("—" if b is None else f"{b:.4f} (max {e['ber_max']:.4f})")
            lines.append(f"| {r['label']} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "## Distortion: strength and MRMS reached",
        "",
        "| method | strength | MRMS of the search | median MRMS of the trials (range) |",
        "|---|---|---|---|",
    ]
    for m in ms:
        d = report["mrms"][m]
        search = (
            "given"
            if d["search_given"]
            else format_value(d["search_mrms"], 3)
            + ("" if d["search_converged"] else " (tolerance not met: the closest)")
        )
        trial = (
            "—"
            if d["trial_median_mrms"] is None
            else f"{format_value(d['trial_median_mrms'], 3)} ({format_value(d['trial_min_mrms'])}"
            f" - {format_value(d['trial_max_mrms'])})"
        )
        strength = "—" if d["strength"] is None else f"{d['strength']:.5g}"
        lines.append(f"| {NAMES.get(m, m)} | {strength} | {search} | {trial} |")
    lines += [
        "",
        "Strength: alpha for Cho, c_nm for jaxmark, found with one key; each trial embeds its",
        "own key at that strength, hence the spread of the trials' MRMS. A Cho search whose",
        "tolerance is not met at its smallest alpha has hit the method's MRMS floor; the",
        "scheme's MRMS is not exactly monotone in c. EER: Gaussian fit of each sample, in log",
        "space (the paper's method); the paper's Cho figures are copied from Cho et al. 2007.",
        "",
    ]
    return "\n".join(lines)


def write_outputs(out: Path, report: dict) -> list[Path]:
    """``out/table3.json`` and ``out/table3.md``."""
    return write_report(out, "table3", report, report_markdown)
