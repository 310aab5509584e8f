"""How embedding and detection grow with the mesh: time and peak memory at 10k to 1M vertices.

    python benchmarks/bench_scaling.py --sizes 10000,100000,1000000 --analyses smoothed,surface

For each analysis and size a new process builds the zoo's fine blob (a closed, bumpy
genus-0 surface, :func:`jaxmark.mesh.zoo.fine_blob`) with about that many vertices, embeds
a key, detects it twice (the second warm) and detects a wrong key. Reported per run: the
seconds of each step, of which the seconds JAX spent tracing, lowering and compiling
(``jax.monitoring``; every process starts with an empty persistent cache, so these are
true compilations, apart from the work), the resident-set peak of the process (``getrusage``)
after the mesh was built and at the end, the embedding's iterations, D_L for the right and a
wrong key, and the largest vertex move over the bounding-box diagonal. A run that fails
(an error, a time-out, memory) is recorded with its reason. Writes ``scaling.json`` and
``scaling.md`` under ``--out``; the Markdown gives seconds and MiB per 100k vertices, so
that growth faster than linear shows as a rising column.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _machine import cpu_model  # noqa: E402
from _report import write_report  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
_JAX_EVENTS = {
    "/jax/core/compile/jaxpr_trace_duration": "trace_s",
    "/jax/core/compile/jaxpr_to_mlir_module_duration": "lower_s",
    "/jax/core/compile/backend_compile_duration": "compile_s",
}


def _rss_mib() -> float:
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # KiB on Linux


def child(n: int, analysis: str, key: str) -> dict:
    """One size and analysis, in this process: the record of :func:`main`'s table."""
    import numpy as np
    from jax import monitoring

    import jaxmark
    from jaxmark.mesh.zoo import fine_blob

    jax_s = dict.fromkeys(_JAX_EVENTS.values(), 0.0)

    def on_duration(event, duration, **_kw):
        if event in _JAX_EVENTS:
            jax_s[_JAX_EVENTS[event]] += duration

    monitoring.register_event_duration_secs_listener(on_duration)

    def step(rec, name, fn):
        before = dict(jax_s)
        t = time.perf_counter()
        out = fn()
        rec[f"{name}_s"] = time.perf_counter() - t
        rec[f"{name}_jax_s"] = {k: jax_s[k] - before[k] for k in jax_s}
        return out

    rec = {"n_target": n, "analysis": analysis, "key": key, "load_before": os.getloadavg()}
    v, f = step(rec, "make", lambda: fine_blob(n))
    rec.update(n_vertices=len(v), n_faces=len(f), rss_after_make_mib=_rss_mib())
    params = jaxmark.Params(analysis=analysis)
    mesh = jaxmark.Mesh(vertices=v, faces=f)
    marked, trace = step(rec, "embed", lambda: jaxmark.embed(mesh, key, params, return_trace=True))
    rec["iterations"] = len(trace.d_low) - 1
    diag = float(np.linalg.norm(v.max(axis=0) - v.min(axis=0)))
    rec["max_move_over_diagonal"] = float(
        np.linalg.norm(np.asarray(marked.vertices) - v, axis=1).max() / diag
    )
    det = step(rec, "detect", lambda: jaxmark.detect(marked, key, params))
    det2 = step(rec, "detect_warm", lambda: jaxmark.detect(marked, key, params))
    wrong = step(rec, "detect_wrong", lambda: jaxmark.detect(marked, key + " wrong", params))
    rec.update(
        d_low=float(det.d_low),
        d_high=float(det.d_high),
        watermarked=bool(det.watermarked),
        repeat_identical=bool(det2.d_low == det.d_low and det2.d_high == det.d_high),
        d_low_wrong=float(wrong.d_low),
        wrong_detected=bool(wrong.watermarked),
        rss_peak_mib=_rss_mib(),
        load_after=os.getloadavg(),
    )
    return rec


def run_one(n: int, analysis: str, key: str, timeout: float) -> dict:
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "JAXMARK_CACHE_DIR": cache}
        cmd = [sys.executable, __file__, "--child", str(n), "--analyses", analysis, "--key", key]
        t = time.perf_counter()
        try:
            p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env)
        except subprocess.TimeoutExpired:
            return {"n_target": n, "analysis": analysis, "failed": f"timed out after {timeout} s"}
        wall = time.perf_counter() - t
    lines = [ln for ln in p.stdout.splitlines() if ln.startswith("{")]
    if p.returncode != 0 or not lines:
        tail = (p.stderr.strip().splitlines() or ["(no output)"])[-1]
        return {"n_target": n, "analysis": analysis, "failed": f"exit {p.returncode}: {tail}",
                "process_s": wall}  # fmt: skip
    rec = json.loads(lines[-1])
    rec["process_s"] = wall
    return rec


def _jax(rec, name):
    j = rec.get(f"{name}_jax_s") or {}
    return sum(j.values())


def markdown(report: dict) -> str:
    lines = [
        "# Embedding and detection against the vertex count",
        "",
        f"`{report['command']}`; commit {report['commit']}, {report['date']}, "
        f"{report['cpu']} ({os.cpu_count()} cores). Each row is a new process with an empty "
        "persistent cache; *jax* is the part of a step's seconds that JAX spent tracing, "
        "lowering and compiling (first use of each shape), *work* the rest. Load average: "
        "1-minute figure before and after the row.",
        "",
        "| analysis | vertices | make s | embed s (jax) | iterations | detect s (jax) | "
        "detect warm s | work s / 100k: embed, detect warm | RSS after make MiB | RSS peak MiB | "
        "peak MiB / 100k | D_L right / wrong | max move / diag | load |",
        "|---|---:|---:|---|---:|---|---:|---|---:|---:|---:|---|---:|---|",
    ]
    for r in report["runs"]:
        if "failed" in r:
            lines.append(f"| {r['analysis']} | ~{r['n_target']} | failed: {r['failed']} |"
                         + " |" * 11)  # fmt: skip
            continue
        per = 1e5 / r["n_vertices"]
        e_work = r["embed_s"] - _jax(r, "embed")
        lines.append(
            f"| {r['analysis']} | {r['n_vertices']} | {r['make_s']:.1f} | "
            f"{r['embed_s']:.1f} ({_jax(r, 'embed'):.1f}) | {r['iterations']} | "
            f"{r['detect_s']:.2f} ({_jax(r, 'detect'):.1f}) | {r['detect_warm_s']:.2f} | "
            f"{e_work * per:.2f}, {r['detect_warm_s'] * per:.2f} | "
            f"{r['rss_after_make_mib']:.0f} | {r['rss_peak_mib']:.0f} | "
            f"{r['rss_peak_mib'] * per:.0f} | {r['d_low']:.4f} / {r['d_low_wrong']:.3f} | "
            f"{r['max_move_over_diagonal']:.1e} | "
            f"{r['load_before'][0]:.1f}-{r['load_after'][0]:.1f} |"
        )
    return "\n".join(lines) + "\n"


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", default="10000,100000,1000000")
    ap.add_argument("--analyses", default="smoothed,surface")
    ap.add_argument("--key", default="bench key 0")
    ap.add_argument("--timeout", type=float, default=3600.0, help="seconds per run")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "scaling"))
    ap.add_argument("--child", type=int, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child is not None:
        print(json.dumps(child(args.child, args.analyses, args.key)), flush=True)
        return
    commit = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short=10", "HEAD"],
                            capture_output=True, text=True).stdout.strip()  # fmt: skip
    report = {
        "command": "python benchmarks/bench_scaling.py " + " ".join(argv or sys.argv[1:]),
        "commit": commit,
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "cpu": cpu_model(),
        "runs": [],
    }
    for analysis in args.analyses.split(","):
        for n in (int(s) for s in args.sizes.split(",")):
            rec = run_one(n, analysis, args.key, args.timeout)
            report["runs"].append(rec)
            print(json.dumps({k: rec.get(k) for k in ("analysis", "n_vertices", "embed_s",
                  "detect_warm_s", "rss_peak_mib", "d_low", "failed")}), flush=True)  # fmt: skip
            write_report(Path(args.out), "scaling", report, markdown)


if __name__ == "__main__":
    main()
