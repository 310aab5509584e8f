"""Per attack level, the right key's D_L and log10 Pfa (median and worst over the trials)
of a ``bench_tables.py`` run, from its ``records.jsonl`` (kept beside the run, not in git).

    python benchmarks/summarize_levels.py benchmarks/results/tables/surface-liris-connectivity-5x5-band
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np


def level_table(folder) -> str:
    rs = [json.loads(line) for line in open(Path(folder) / "records.jsonl")]
    levels = [a for a in dict.fromkeys(r["attack"] for r in rs) if a != "(embedding)"]
    meshes = sorted({r["mesh"] for r in rs})
    head = "".join(f" {m} D_L median (min) | {m} log10 Pfa median (max) |" for m in meshes)
    out = ["| attack |" + head, "|---|" + "---|---|" * len(meshes)]
    for a in levels:
        cells = []
        for m in meshes:
            h1 = [r for r in rs if r["mesh"] == m and r["attack"] == a and r["role"] == "h1"]
            d = [r["d_low"] for r in h1 if r["d_low"] is not None and r["d_low"] == r["d_low"]]
            lp = [r["log10_pfa_low"] for r in h1 if r["log10_pfa_low"] is not None]
            cells.append(f"{np.median(d):.4f} ({min(d):.4f})" if d else "n/a")
            cells.append(f"{np.median(lp):.1f} ({max(lp):.1f})" if lp else "n/a")
        out.append(f"| {a} | " + " | ".join(cells) + " |")
    return "\n".join(out) + "\n"


if __name__ == "__main__":
    for folder in sys.argv[1:]:
        print(level_table(folder), end="")
