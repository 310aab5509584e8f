"""MRMS and noise robustness against the distribution of the patch radii L_M.

    python benchmarks/bench_radius.py --mesh bunny.obj --keys 3 \
        --ranges 0.6-0.9,0.5-0.75 [--out benchmarks/results/radius.jsonl]

The paper leaves the patch size open; the MRMS of an embedding grows steeply
with it (displaced area and coefficient size both grow with L_M), and so does
the averaging that makes the mark survive noise. For each radius range
(``Params.radius_min``-``radius_max``, in units of sqrt(A / (pi K))) and key:
the embedding time and iterations, D_L with the right key, the Metro MRMS,
and D_L after 0.3% uniform noise (three seeds). One JSON line per embedding is
appended to ``--out``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import jaxmark
from jaxmark.attacks.noise import uniform_noise
from jaxmark.metrics import mrms

SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "meshes"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mesh", default="bunny.obj")
    ap.add_argument("--keys", type=int, default=3)
    ap.add_argument("--ranges", default="0.6-0.9,0.5-0.75")
    ap.add_argument("--noise-seeds", type=int, default=3)
    ap.add_argument("--out", default="benchmarks/results/radius.jsonl")
    ap.add_argument("--shared", default=str(SHARED), help="folder of the reference meshes")
    args = ap.parse_args()
    ranges = [tuple(float(x) for x in r.split("-")) for r in args.ranges.split(",")]
    m = jaxmark.load_mesh(Path(args.shared) / args.mesh)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    for lo, hi in ranges:
        p = jaxmark.Params(radius_min=lo, radius_max=hi)
        for k in range(args.keys):
            key = f"radius exp {k}"
            t = time.perf_counter()
            marked, trace = jaxmark.embed(m, key, p, return_trace=True)
            embed_s = time.perf_counter() - t
            det = jaxmark.detect(marked, key, p)
            noisy = []
            for s in range(args.noise_seeds):
                v, f = uniform_noise(marked.vertices, marked.faces, percent=0.3, seed=s)
                noisy.append(jaxmark.detect(jaxmark.Mesh(vertices=v, faces=f), key, p).d_low)
            rec = {
                "mesh": args.mesh,
                "radius": [lo, hi],
                "key": k,
                "embed_s": embed_s,
                "iterations": len(trace.d_low) - 1,
                "d_low": det.d_low,
                "mrms": mrms(m.vertices, m.faces, marked.vertices, marked.faces),
                "d_low_noise03": noisy,
            }
            with out.open("a") as fh:
                fh.write(json.dumps(rec) + "\n")
            print(json.dumps(rec), flush=True)


if __name__ == "__main__":
    main()
