"""Measure Cho et al.'s Methods I and II on one mesh: BER, MRMS, timings.

    python -m jaxmark.baselines.measure ../shared/meshes/bunny.obj
    python -m jaxmark.baselines.measure bunny.obj --target-mrms 0.41e-4 --attacks --json

For each method: embedding time, extraction time (median of ``--repeats``), passes, BER
and log10 Pfa without attack, MRMS (Metro, 100,000 samples per surface, seed 0) at the
default alpha; with ``--target-mrms`` the alpha that gives that MRMS (bisection; when
the target lies below the method's distortion floor, the smallest alpha tried, flagged
``target_reached: false``) and the same figures there; with ``--attacks`` the BER after
the paper's Table III attacks (simplification 0.3, 0.5, 0.7 of the vertices; noise 0.1,
0.2, 0.3 %, one seed each) at each measured alpha. Key derivation (PBKDF2, done once)
is not part of the timings.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings

import numpy as np

from jaxmark.baselines import ChoParams, ChoWarning, cho2007, cho_key
from jaxmark.mesh.loaders import load_mesh
from jaxmark.mesh.mesh_type import Mesh
from jaxmark.metrics import mrms

#: The report's label of each Table III preset (:data:`jaxmark.attacks.TABLE3_ATTACKS`).
TABLE3_ATTACKS = (
    ("simplification 0.3", "table3_simplification_0.3"),
    ("simplification 0.5", "table3_simplification_0.5"),
    ("simplification 0.7", "table3_simplification_0.7"),
    ("noise 0.1%", "table3_noise_0.1"),
    ("noise 0.2%", "table3_noise_0.2"),
    ("noise 0.3%", "table3_noise_0.3"),
)


def _median_time(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return float(np.median(times))


def measure_point(mesh: Mesh, key, params: ChoParams, *, repeats: int, attacks: bool) -> dict:
    t = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ChoWarning)
        marked, trace = cho2007.embed(mesh, key, params=params, return_trace=True)
    embed_s = time.perf_counter() - t
    extract_s = _median_time(lambda: cho2007.extract(marked, key, params), repeats)
    det = cho2007.detect(marked, key, params)
    out = {
        "alpha": params.alpha,
        "embed_s": round(embed_s, 4),
        "extract_s": round(extract_s, 4),
        "passes": trace.passes,
        "converged": trace.converged,
        "warnings": [str(w.message) for w in caught],
        "ber": det.ber,
        "log10_pfa": round(det.log10_pfa, 3),
        "mrms": mrms(mesh.vertices, mesh.faces, marked.vertices, marked.faces, seed=0),
        "min_bin_count": int(trace.counts.min()),
    }
    if attacks:
        from jaxmark.attacks import preset

        bers = {}
        for label, name in TABLE3_ATTACKS:
            fn, kw = preset(name)
            v, f = fn(marked.vertices, marked.faces, seed=1, **kw)
            bers[label] = cho2007.detect(Mesh(v, f), key, params).ber
        out["attack_ber"] = bers
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m jaxmark.baselines.measure", description=__doc__)
    ap.add_argument("mesh", help="mesh file (OBJ, PLY, OFF, STL, GLB)")
    ap.add_argument(
        "--methods", nargs="+", default=["mean", "variance"], choices=["mean", "variance"]
    )
    ap.add_argument("--n-bits", type=int, default=64)
    ap.add_argument("--key", default="jaxmark cho2007 measure")
    ap.add_argument("--centre", default="surface", choices=["surface", "vertex"])
    ap.add_argument("--repeats", type=int, default=20, help="extraction timing repeats")
    ap.add_argument("--target-mrms", type=float, default=None)
    ap.add_argument("--attacks", action="store_true", help="BER after the Table III attacks")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    args = ap.parse_args(argv)

    mesh = load_mesh(args.mesh)
    key = cho_key(args.key)
    report = {"mesh": args.mesh, "n_vertices": mesh.n_vertices, "n_faces": mesh.n_faces}
    for method in args.methods:
        params = ChoParams(method=method, n_bits=args.n_bits, centre=args.centre)
        entry = {
            "default": measure_point(mesh, key, params, repeats=args.repeats, attacks=args.attacks)
        }
        if args.target_mrms is not None:
            t = time.perf_counter()
            search = cho2007.strength_for_mrms(
                mesh, key, args.target_mrms, params, on_unreachable="closest", return_search=True
            )
            entry["search_s"] = round(time.perf_counter() - t, 2)
            entry["search_evaluations"] = search.evaluations
            entry["target_reached"] = search.converged
            entry["at_target"] = measure_point(
                mesh,
                key,
                params.replace(alpha=search.strength),
                repeats=args.repeats,
                attacks=args.attacks,
            )
        report[method] = entry
    if args.json:
        print(json.dumps(report, indent=1))
    else:
        print(f"{args.mesh}: {mesh.n_vertices} vertices, {mesh.n_faces} faces, {args.n_bits} bits")
        for method in args.methods:
            for label, point in report[method].items():
                if not isinstance(point, dict):
                    continue
                line = (
                    f"  {method:8s} {label:9s} alpha={point['alpha']:.4g} BER={point['ber']:.4f} "
                    f"log10Pfa={point['log10_pfa']:.2f} MRMS={point['mrms']:.3e} "
                    f"embed={point['embed_s']:.3f}s extract={point['extract_s'] * 1e3:.1f}ms "
                    f"passes={point['passes']}"
                )
                if label == "at_target" and not report[method]["target_reached"]:
                    line += "  (target below this method's MRMS floor)"
                print(line)
                for name, ber in point.get("attack_ber", {}).items():
                    print(f"      {name:20s} BER={ber:.4f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
