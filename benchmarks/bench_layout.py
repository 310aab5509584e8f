"""Layout stability: how often an attack changes which patches the blind analysis
places, and how far it moves the coefficients of the patches it keeps.

    python benchmarks/bench_layout.py                          # zoo + fandisk + bunny
    python benchmarks/bench_layout.py --meshes fandisk,tube --keys 5

For each mesh (unmarked: the watermark moves the surface far less than an attack),
analysis ("surface", "smoothed") and key, the patches of the mesh are compared
with those of each attacked copy (the attacks of ``bench_surface``), patch by
candidate id: kept (same candidate, radius within 5%), rescaled (same candidate,
another scale: the surface layout's scales are 15% apart), lost, new. For the kept patches, the
median over patches of the median relative change of their low-band coefficients
(those of at least t_min): the frame's drift and the noise in u, against a lattice
cell of about c. A rescaled, lost or new patch votes near chance at detection.

Writes ``benchmarks/results/surface/layout.json`` and ``layout.md``.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np
from _report import write_report
from bench_surface import ATTACKS, DEFAULT, load

import jaxmark
from jaxmark.attacks import LIRIS_ATTACKS, PAPER_ATTACKS
from jaxmark.scheme.watermark import analyzer_for
from jaxmark.spheroidal.legendre import degrees_orders

OUT = Path(__file__).resolve().parent / "results" / "surface"
RESCALED = 0.05  # a radius changed by more than this (relative) took another scale


def analyse(v, f, key, params):
    an = analyzer_for(len(v), f, params)
    a = an.analyze(np.asarray(v)[an.vertices], jaxmark.key_streams(key), require_all=False,
                   with_maps=False)  # fmt: skip
    pairs = zip(a.patch_ids, a.radii, strict=True)
    return {int(j): (float(r), a.coeffs[k]) for k, (j, r) in enumerate(pairs)}


def compare(base, other, params):
    """Counts of kept / rescaled / lost / new patches and the kept ones' median
    relative low-band coefficient change."""
    n, _ = degrees_orders(params.n_high)
    low = n <= params.n_low
    kept, rescaled, rel = 0, 0, []
    for j, (r, c) in base.items():
        if j not in other:
            continue
        r2, c2 = other[j]
        if abs(r2 - r) > RESCALED * r:
            rescaled += 1
            continue
        kept += 1
        big = low & (np.abs(c) >= params.t_min)
        if big.any():
            rel.append(float(np.median(np.abs(c2[big] - c[big]) / np.abs(c[big]))))
    lost = sum(j not in other for j in base)
    new = sum(j not in base for j in other)
    return {"kept": kept, "rescaled": rescaled, "lost": lost, "new": new,
            "kept_rel_change": float(np.median(rel)) if rel else float("nan")}  # fmt: skip


def markdown(rep):
    lines = [
        "# Layout stability under attacks (unmarked meshes)",
        "",
        f"`{rep['command']}`; load average {rep['load_average'][0]:.2f} -> "
        f"{rep['load_average'][1]:.2f}, {rep['seconds']:.0f} s, code at {rep['code']}.",
        "",
        "Per mesh, analysis and attack, summed over the keys: patches kept (same "
        "candidate, radius within 5%), rescaled, lost and new (of K per key), and the median "
        "over kept patches of their low-band coefficients' median relative change "
        "(the lattice cell is about c = 0.01).",
        "",
        "| mesh | analysis | attack | kept | rescaled | lost | new | kept: rel. change |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rep["rows"]:
        lines.append(
            f"| {r['mesh']} | {r['analysis']} | {r['attack']} | {r['kept']} | {r['rescaled']} "
            f"| {r['lost']} | {r['new']} | {r['kept_rel_change']:.4f} |"
        )
    return "\n".join(lines) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--meshes", default=DEFAULT)
    ap.add_argument("--analyses", default="surface,smoothed")
    ap.add_argument("--keys", type=int, default=5)
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args(argv)
    import subprocess

    code = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                          text=True, cwd=Path(__file__).parents[1]).stdout.strip()  # fmt: skip
    load0, t0, rows = os.getloadavg()[0], time.perf_counter(), []
    for name in args.meshes.split(","):
        mesh = load(name)
        if mesh is None:
            print(f"{name}: not found, skipped", flush=True)
            continue
        v, f = mesh
        attacked = {}
        for att in ATTACKS:
            fn, kw = PAPER_ATTACKS.get(att) or LIRIS_ATTACKS[att]
            attacked[att] = fn(v, f, **kw, seed=1)
        for analysis in args.analyses.split(","):
            params = jaxmark.Params(analysis=analysis)
            sums = {att: [] for att in ATTACKS}
            for k in range(args.keys):
                key = f"bench key {k}"
                base = analyse(v, f, key, params)
                for att, (va, fa) in attacked.items():
                    sums[att].append(compare(base, analyse(va, fa, key, params), params))
            for att, cs in sums.items():
                row = {"mesh": name, "analysis": analysis, "attack": att, "keys": args.keys}
                for q in ("kept", "rescaled", "lost", "new"):
                    row[q] = int(sum(c[q] for c in cs))
                row["kept_rel_change"] = float(np.nanmedian([c["kept_rel_change"] for c in cs]))
                rows.append(row)
                one = {"command": "", "load_average": [0, 0], "seconds": 0, "code": code}
                print(markdown({**one, "rows": [row]}).splitlines()[-1], flush=True)
    rep = {
        "command": "python benchmarks/bench_layout.py " + " ".join(argv or os.sys.argv[1:]),
        "load_average": [load0, os.getloadavg()[0]],
        "seconds": time.perf_counter() - t0,
        "code": code,
        "rows": rows,
    }
    for p in write_report(args.out, "layout", rep, markdown):
        print("wrote", p)


if __name__ == "__main__":
    main()
