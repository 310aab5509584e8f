"""The zoo table of a ``bench_surface.py`` run: one row per shape from the ``surface.json``
files of the given folders (a run split into parts a/, b/ gives both); with ``--shared``,
the four shared meshes with the paper's Table II MRMS beside their own.

    python benchmarks/summarize_zoo.py benchmarks/results/surface/zoo-10keys-9ddf5cc/a
    python benchmarks/summarize_zoo.py --shared benchmarks/results/surface/shared-10keys-ceiling-0.01
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

TABLE_II = {"fandisk": 1.9e-4, "bunny": 1.3e-4, "horse": 2.2e-4, "igea": 5e-5}
"""The paper's Table II: median MRMS at c = 0.01."""
ORDER = ["torus", "tube", "hemisphere", "genus2", "plate", "capsule", "c_shape", "components",
         "coarse", "fine"]  # fmt: skip


def zoo_table(folders, shared: bool = False) -> str:
    rows = []
    for folder in folders:
        d = json.load(open(Path(folder) / "surface.json"))
        rows += d["records"] if isinstance(d, dict) and "records" in d else d
    ref = " (Table II)" if shared else ""
    out = [
        f"| shape (vertices) | keys embedded | iterations median / max | MRMS median / max{ref} | "
        "MRMS > 3e-4 | D_L min | wrong keys: n, mean +- sd, max |",
        "|---|---|---|---|---|---|---|",
    ]
    for name in TABLE_II if shared else ORDER:
        rs = [r for r in rows if r["mesh"] == name]
        ok = [r for r in rs if r.get("d_low") is not None and not r.get("error")]
        if not ok:
            continue
        it = [r["iterations"] for r in ok]
        m = [r["mrms"] for r in ok]
        h = [r["h0_wrong_keys"] for r in ok]
        n = sum(x["n"] for x in h)
        mean = sum(x["mean"] * x["n"] for x in h) / n
        sd = np.sqrt(sum((x["std"] ** 2 + x["mean"] ** 2) * x["n"] for x in h) / n - mean**2)
        out.append(
            f"| {name} ({rs[0]['vertices']:,}) | {len(ok)}/{len(rs)} | {int(np.median(it))} / "
            f"{max(it)} | {np.median(m):.1e} / {max(m):.1e}"
            + (f" ({TABLE_II[name]:.1e})" if shared else "")
            + f" | {sum(x > 3e-4 for x in m)} | "
            f"{min(r['d_low'] for r in ok):.4f} | {n}, {mean:.3f} +- {sd:.3f}, "
            f"{max(x['max'] for x in h):.3f} |"
        )
    return "\n".join(out)


if __name__ == "__main__":
    args = sys.argv[1:]
    print(zoo_table([a for a in args if a != "--shared"], shared="--shared" in args))
