"""The two analyses side by side ("smoothed", the paper's, and "surface"): embed on
procedural zoo shapes and the shared meshes, then detect under a change of
tessellation, noise and smoothing.

    python benchmarks/bench_surface.py                       # zoo + fandisk + bunny
    python benchmarks/bench_surface.py --meshes torus,tube --keys 2

Writes ``benchmarks/results/surface/surface.json`` (one record per mesh, analysis
and key, appended as they finish) and ``surface.md``. A failed embedding is a
record with its error (the embedder refuses rather than return an undetected
mesh). Timings include compilation on the first mesh of each analysis.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

import jaxmark
from jaxmark import metrics
from jaxmark.attacks import LIRIS_ATTACKS, PAPER_ATTACKS
from jaxmark.mesh.zoo import zoo_mesh

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "meshes"
OUT = ROOT / "benchmarks" / "results" / "surface"
ATTACKS = ["subdivision_midpoint", "H_simplification_0.2", "B_noise_0.3", "E_taubin_2"]
DEFAULT = "torus,genus2,tube,hemisphere,plate,capsule,c_shape,components,coarse,fandisk,bunny"


def load(name):
    if name in ("fandisk", "bunny", "horse", "igea"):
        ext = "obj" if name in ("fandisk", "bunny") else "ply"
        path = SHARED / f"{name}.{ext}"
        if not path.exists():
            return None
        m = jaxmark.load_mesh(path)
        return np.asarray(m.vertices), np.asarray(m.faces)
    return zoo_mesh(name)


def run_one(name, v, f, analysis, key, wrong_keys=1, strength=None, t_min=None, **changes):
    params = jaxmark.Params(analysis=analysis, **changes)
    if strength is not None:
        params = params.replace(strength=strength)
    if t_min is not None:
        params = params.replace(t_min=t_min)
    mesh = jaxmark.Mesh(vertices=v, faces=f)
    rec = {"mesh": name, "analysis": analysis, "key": key, "vertices": len(v),
           "strength": params.strength, "t_min": params.t_min,
           "lattice_floor": params.lattice_floor, "lattice_ceiling": params.lattice_ceiling,
           "high_band": params.high_band}  # fmt: skip
    t = time.perf_counter()
    try:
        marked, trace = jaxmark.embed(mesh, key, params, return_trace=True)
    except ValueError as exc:
        rec.update(error=str(exc), embed_s=time.perf_counter() - t)
        return rec
    rec["embed_s"] = time.perf_counter() - t
    rec["iterations"] = len(trace.d_low) - 1
    mv = np.asarray(marked.vertices)
    rec["mrms"] = float(metrics.mrms(v, f, mv, f))
    t = time.perf_counter()
    rec["d_low"] = float(jaxmark.detect(marked, key, params).d_low)
    rec["detect_s"] = time.perf_counter() - t
    wrong = [float(jaxmark.detect(marked, f"{key}-wrong-{i}", params).d_low)
             for i in range(wrong_keys)]  # fmt: skip
    rec["d_low_wrong_key"] = wrong[0]
    rec["h0_wrong_keys"] = {"n": len(wrong), "mean": float(np.mean(wrong)),
                            "std": float(np.std(wrong)), "max": float(np.max(wrong))}  # fmt: skip
    for att in ATTACKS:
        fn, kw = PAPER_ATTACKS.get(att) or LIRIS_ATTACKS[att]
        va, fa = fn(mv, f, **kw, seed=1)
        try:
            d = jaxmark.detect(jaxmark.Mesh(vertices=va, faces=fa), key, params)
            rec[att] = {"d_low": float(d.d_low), "log10_pfa": float(d.log10_pfa_low)}
        except ValueError as exc:
            rec[att] = {"error": str(exc)}
    return rec


def table(records):
    head = (
        "| mesh | analysis | c | n | iters | MRMS | D_L | wrong key | " + " | ".join(ATTACKS) + " |"
    )
    lines = [head, "|" + "---|" * (8 + len(ATTACKS))]
    for r in records:
        if "error" in r:
            lines.append(f"| {r['mesh']} | {r['analysis']} | {r.get('strength', '')} | "
                         f"{r['vertices']} | failed: "
                         f"{r['error'][:70]} |" + " |" * (3 + len(ATTACKS)))  # fmt: skip
            continue
        att = [f"{r[a]['d_low']:.3f}" if "d_low" in r[a] else "error" for a in ATTACKS]
        lines.append(
            f"| {r['mesh']} | {r['analysis']} | {r.get('strength', '')} | {r['vertices']} | "
            f"{r['iterations']} | "
            f"{r['mrms']:.2e} | {r['d_low']:.4f} | {r['d_low_wrong_key']:.3f} | "
            + " | ".join(att)
            + " |"
        )
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--meshes", default=DEFAULT)
    ap.add_argument("--analyses", default="surface,smoothed")
    ap.add_argument("--keys", type=int, default=1)
    ap.add_argument("--out", default=str(OUT))
    ap.add_argument("--wrong-keys", type=int, default=1, help="wrong keys per embedding (H0)")
    ap.add_argument("--attacks", default=",".join(ATTACKS), help="presets, comma-separated")
    ap.add_argument("--strength", type=float, help="c (default: the analysis's default)")
    ap.add_argument("--first-key", type=int, default=0, help="keys 'bench key K', K from this")
    ap.add_argument("--t-min", type=float, help="t_min (default: Params')")
    ap.add_argument("--lattice-floor", type=float, default=0.0, help="Params.lattice_floor u0")
    ap.add_argument("--lattice-ceiling", type=float, default=0.0, help="Params.lattice_ceiling U1")
    ap.add_argument("--no-high-band", action="store_true", help="Params(high_band=False)")
    args = ap.parse_args()
    ATTACKS[:] = [a for a in args.attacks.split(",") if a]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    records = []
    for name in args.meshes.split(","):
        mesh = load(name)
        if mesh is None:
            print(f"skip {name}: not available")
            continue
        for analysis in args.analyses.split(","):
            for k in range(args.first_key, args.first_key + args.keys):
                rec = run_one(name, *mesh, analysis, f"bench key {k}", args.wrong_keys,
                              args.strength, args.t_min, lattice_floor=args.lattice_floor,
                              lattice_ceiling=args.lattice_ceiling,
                              high_band=not args.no_high_band)  # fmt: skip
                rec["load_average"] = os.getloadavg()[0]
                records.append(rec)
                print(json.dumps(rec), flush=True)
                (out / "surface.json").write_text(json.dumps(records, indent=1))
                (out / "surface.md").write_text(
                    "# The two analyses on the zoo and the shared meshes\n\n"
                    "`python benchmarks/bench_surface.py` (D_L after each attack; "
                    "detection threshold about 0.75 at Pfa 1e-9 for 7 patches).\n\n"
                    + table(records)
                    + "\n"
                )


if __name__ == "__main__":
    main()
