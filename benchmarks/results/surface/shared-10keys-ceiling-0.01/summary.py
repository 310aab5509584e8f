"""Summarize surface.json (the four shared meshes, 10 keys) as the table of the README."""
import json
from pathlib import Path

import numpy as np

here = Path(__file__).parent
rows = json.load(open(here / "surface.json"))
table2 = {"fandisk": 1.9e-4, "bunny": 1.3e-4, "horse": 2.2e-4, "igea": 5e-5}
print("| shape (vertices) | keys embedded | iterations median / max | MRMS median / max (Table II) | D_L min | wrong keys: n, mean, max |")
print("|---|---|---|---|---|---|")
for name in ("fandisk", "bunny", "horse", "igea"):
    rs = [r for r in rows if r["mesh"] == name]
    ok = [r for r in rs if not r.get("error")]
    if not ok:
        continue
    it = [r["iterations"] for r in ok]
    m = [r["mrms"] for r in ok]
    h = [r["h0_wrong_keys"] for r in ok]
    n = sum(x["n"] for x in h)
    mean = sum(x["mean"] * x["n"] for x in h) / n
    print(f"| {name} ({rs[0]['vertices']:,}) | {len(ok)}/{len(rs)} | {np.median(it):g} / {max(it)} | "
          f"{np.median(m):.1e} / {max(m):.1e} ({table2[name]:.1e}) | {min(r['d_low'] for r in ok):.4f} | "
          f"{n}, {mean:.3f}, {max(x['max'] for x in h):.3f} |")
