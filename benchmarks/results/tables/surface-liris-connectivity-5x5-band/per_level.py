"""D_L and log10 Pfa of the right key per level (median and worst of 5 trials), from records.jsonl."""
import json
from pathlib import Path

import numpy as np

rs = [json.loads(line) for line in open(Path(__file__).parent / "records.jsonl")]
levels = [a for a in dict.fromkeys(r["attack"] for r in rs) if a != "(embedding)"]
print("| attack | bunny D_L median (min) | bunny log10 Pfa median (max) | fandisk D_L median (min) | fandisk log10 Pfa median (max) |")
print("|---|---|---|---|---|")
for a in levels:
    cells = []
    for m in ("bunny", "fandisk"):
        h1 = [r for r in rs if r["mesh"] == m and r["attack"] == a and r["role"] == "h1"]
        d = [r["d_low"] for r in h1 if r["d_low"] is not None and r["d_low"] == r["d_low"]]
        lp = [r["log10_pfa_low"] for r in h1 if r["log10_pfa_low"] is not None]
        cells.append(f"{np.median(d):.4f} ({min(d):.4f})" if d else "n/a")
        cells.append(f"{np.median(lp):.1f} ({max(lp):.1f})" if lp else "n/a")
    print(f"| {a} | " + " | ".join(cells) + " |")
