"""Markdown summary of benchmarks/results/tune/<mesh>.json (written by bench_tune.py).

python benchmarks/summarize_tune.py > benchmarks/results/tune/README.md
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

RESULTS = Path(__file__).resolve().parent / "results" / "tune"


def _eer(x):
    return "n/a" if x is None else f"{10.0**x:.1e}"


def mesh_section(name: str, d: dict) -> list[str]:
    e = d["eer"]
    out = [f"## {name}", ""]
    n_h1 = len(e["uniform"]["attacks"]["A_similarity"]["d_low"])
    mu, mt = (np.median(e[lab]["mrms"]) for lab in ("uniform", "tuned"))
    out += [
        f"Keys {', '.join(e['keys'])} ({n_h1} H1 detections per attack: keys x attack seeds); "
        f"skipped: {len(e['skipped_keys'])}; attacked meshes that could not be analysed: "
        f"{len(e.get('failures', []))}. Tuned strengths scaled to the uniform embedding's real "
        f"MRMS: {'yes' if e.get('match_mrms') else 'no'}. Tuner: {e['steps']} steps against "
        f"{', '.join(e['train_attacks'])} (differentiable), worst-case weight {e['worst']}.",
        "",
        f"Median MRMS (Metro): uniform c = 0.01 {mu:.3e}, tuned {mt:.3e} "
        f"(tuned / uniform {mt / mu:.2f}"
        + (
            "; the tuned band was scaled to each key's uniform MRMS)."
            if e.get("match_mrms")
            else "; the tuner holds the MRMS proxy of the uniform embedding, not the real MRMS)."
        ),
        "",
        "| attack (real, paper's) | mean D_L uniform | mean D_L tuned | EER uniform | EER tuned "
        "| EER factor (uniform / tuned) |",
        "|---|---|---|---|---|---|",
    ]
    for att, u in e["uniform"]["attacks"].items():
        t = e["tuned"]["attacks"][att]
        du = np.nanmean(np.array(u["d_low"], dtype=float))
        dt = np.nanmean(np.array(t["d_low"], dtype=float))
        fac = (
            "n/a"
            if u["log10_eer"] is None or t["log10_eer"] is None
            else f"{10.0 ** (u['log10_eer'] - t['log10_eer']):.2g}"
        )
        out.append(
            f"| {att} | {du:.4f} | {dt:.4f} | {_eer(u['log10_eer'])} | {_eer(t['log10_eer'])} "
            f"| {fac} |"
        )
    a = d.get("adversarial")
    if a:
        out += ["", "MRMS at which each attack first takes D_L under the detector's threshold "
                "(uniform embedding of the first key):", "",
                "| attack | MRMS that defeats the detector |", "|---|---|"]  # fmt: skip
        for k, lab in (("white_box", "adversarial, white-box (with the key)"),
                       ("no_key", "adversarial, without the key (surrogate)"),
                       ("noise", "uniform noise"), ("taubin", "Taubin smoothing")):  # fmt: skip
            v = a.get(k, {}).get("mrms")
            out.append(f"| {lab} | {'n/a' if v is None else f'{v:.2e}'} |")
    return out + [""]


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    folder = Path(argv[0]) if argv else RESULTS
    lines = [
        "# Strength tuner and adversarial attacks, measured",
        "",
        "From `python benchmarks/bench_tune.py --mesh MESH` (see its docstring); EER from "
        "Gaussian fits of H1 (right key, attacked) against H0 (1000 random watermark sequences "
        "per attacked mesh, the paper's protocol), in log space. With this few H1 samples the "
        "EERs are indicative. Shared 2-core machine, under load from other benchmarks.",
        "",
    ]
    for name in ("bunny", "fandisk"):
        p = folder / f"{name}.json"
        if p.exists():
            lines += mesh_section(name, json.loads(p.read_text()))
    sys.stdout.write("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
