"""Summarize the zoo runs a/ and b/ (surface.json) as the table of the README."""
import json, sys, numpy as np
from pathlib import Path
here = Path(__file__).parent
rows = []
for part in ("a",):
    d = json.load(open(here / part / "surface.json"))
    rows += d["records"] if isinstance(d, dict) and "records" in d else d
order = ["torus", "tube", "hemisphere", "genus2", "plate", "capsule", "c_shape", "components", "coarse"]
print("| shape (vertices) | keys embedded | iterations median / max | MRMS median / max | MRMS > 3e-4 | D_L min | wrong keys: n, mean +- sd, max |")
print("|---|---|---|---|---|---|---|")
for name in order:
    rs = [r for r in rows if r["mesh"] == name]
    if not rs:
        continue
    ok = [r for r in rs if r.get("d_low") is not None and not r.get("error")]
    it = [r["iterations"] for r in ok]; m = [r["mrms"] for r in ok]
    h = [r["h0_wrong_keys"] for r in ok]
    n = sum(x["n"] for x in h)
    mean = sum(x["mean"] * x["n"] for x in h) / n
    sd = np.sqrt(sum((x["std"] ** 2 + x["mean"] ** 2) * x["n"] for x in h) / n - mean ** 2)
    print(f"| {name} ({rs[0]['vertices']:,}) | {len(ok)}/{len(rs)} | {int(np.median(it))} / {max(it)} | {np.median(m):.1e} / {max(m):.1e} | {sum(x > 3e-4 for x in m)} | {min(r['d_low'] for r in ok):.4f} | {n}, {mean:.3f} +- {sd:.3f}, {max(x['max'] for x in h):.3f} |")
