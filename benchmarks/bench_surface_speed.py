"""Where the time of an embedding with the surface analysis goes, warm.

    python benchmarks/bench_surface_speed.py --meshes fandisk,bunny --keys 4
    PYTHONPATH=/path/to/other/checkout python benchmarks/bench_surface_speed.py ...  # compare

For each mesh: one embedding and one detection to compile (their seconds reported apart as
``first_*``), then ``--keys`` keys, each timed warm: the embedding (its iterations), the
detection of the marked mesh, and the parts of one analysis of the original mesh with that
key: the key-independent preparation (volume frame, per-face tables), the layout and the
quadrature (``analyze`` without maps), and the embedder's derivative maps of the K patches
(``with_maps``). Writes ``surface_speed.json`` and ``.md`` under ``--out``, with the load
average before and after each key and the jaxmark source the run imported.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _machine import cpu_model  # noqa: E402
from _report import write_report  # noqa: E402
from bench_surface import load  # noqa: E402

import jaxmark  # noqa: E402
from jaxmark.scheme.surface import SurfaceAnalyzer  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def time_key(name, v, f, key, params):
    mesh = jaxmark.Mesh(vertices=v, faces=f)
    rec = {"mesh": name, "key": key, "load_before": os.getloadavg()[0]}
    t = time.perf_counter()
    marked, trace = jaxmark.embed(mesh, key, params, return_trace=True)
    rec["embed_s"] = time.perf_counter() - t
    rec["iterations"] = len(trace.d_low) - 1
    t = time.perf_counter()
    det = jaxmark.detect(marked, key, params)
    rec["detect_s"] = time.perf_counter() - t
    rec["d_low"] = float(det.d_low)
    an = SurfaceAnalyzer(len(v), f, params)
    x = v[an.vertices]
    streams = jaxmark.key_streams(key)
    t = time.perf_counter()
    pr = an.prepare(x)
    rec["prepare_s"] = time.perf_counter() - t
    t = time.perf_counter()
    a = an.analyze(x, streams, prepared=pr, with_maps=False)
    rec["layout_quadrature_s"] = time.perf_counter() - t
    t = time.perf_counter()
    an.with_maps(a)
    rec["maps_s"] = time.perf_counter() - t
    rec["load_after"] = os.getloadavg()[0]
    return rec


def markdown(rep):
    lines = [
        "# Surface analysis: warm seconds of an embedding and its parts",
        "",
        f"`{rep['command']}`, jaxmark from `{rep['jaxmark']}`; {rep['cpu']}, {rep['cores']} cores.",
        "",
        "| mesh | key | embed s (iterations) | detect s | prepare s | layout + quadrature s "
        "| maps s | D_L | load |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rep["records"]:
        lines.append(
            f"| {r['mesh']} | {r['key']} | {r['embed_s']:.2f} ({r['iterations']}) | "
            f"{r['detect_s']:.2f} | {r['prepare_s']:.2f} | {r['layout_quadrature_s']:.2f} | "
            f"{r['maps_s']:.2f} | {r['d_low']:.4f} | {r['load_before']:.1f}-{r['load_after']:.1f} |"
        )
    lines += ["", "| mesh | first embed s | first detect s | median embed s | median detect s |",
              "|---|---|---|---|---|"]  # fmt: skip
    for m, s in rep["summary"].items():
        lines.append(
            f"| {m} | {s['first_embed_s']:.2f} | {s['first_detect_s']:.2f} | "
            f"{s['median_embed_s']:.2f} | {s['median_detect_s']:.2f} |"
        )
    return "\n".join(lines) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--meshes", default="fandisk,bunny")
    ap.add_argument("--keys", type=int, default=4)
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "surface" / "speed"))
    args = ap.parse_args(argv)
    params = jaxmark.Params(analysis="surface")
    rep = {
        "command": "python benchmarks/bench_surface_speed.py " + " ".join(argv or sys.argv[1:]),
        "jaxmark": str(Path(jaxmark.__file__).resolve().parent),
        "cpu": cpu_model(),
        "cores": os.cpu_count(),
        "records": [],
        "summary": {},
    }
    for name in args.meshes.split(","):
        got = load(name)
        if got is None:
            print(f"{name}: not found, skipped")
            continue
        v, f = got
        t = time.perf_counter()
        marked = jaxmark.embed(jaxmark.Mesh(vertices=v, faces=f), "warm-up key", params)
        first_embed = time.perf_counter() - t
        t = time.perf_counter()
        jaxmark.detect(marked, "warm-up key", params)
        first_detect = time.perf_counter() - t
        recs = [time_key(name, v, f, f"bench key {k}", params) for k in range(args.keys)]
        for r in recs:
            print(r, flush=True)
        rep["records"] += recs
        rep["summary"][name] = {
            "first_embed_s": first_embed,
            "first_detect_s": first_detect,
            "median_embed_s": float(np.median([r["embed_s"] for r in recs])),
            "median_detect_s": float(np.median([r["detect_s"] for r in recs])),
        }
        write_report(Path(args.out), "surface_speed", rep, markdown)
    print(markdown(rep))


if __name__ == "__main__":
    main()
