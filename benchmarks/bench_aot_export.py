"""Experiment: what serializing the traced kernels (``jax.export``) would save a new process.

The persistent compilation cache keeps XLA's executables, but every new process still traces
the Python functions and lowers them to StableHLO before it can look the executable up
(``benchmarks/results/cold_start.md``: about 1.3 s of a warm ``jaxmark detect`` on the
bunny). ``jax.export`` can keep the lowered module itself: a later process deserializes it
and calls it, without tracing. This script measures that on the three largest kernels of a
detection (``detection_ratio._detection_ratio``, ``tail._threshold_saddlepoint`` and the two
kernels of ``sampling.face_sums``), wrapped here, in the measuring process only, by replacing the
module attributes the detection looks up (the library itself is unchanged):

    python benchmarks/bench_aot_export.py [--reps 3] [--mesh ../shared/meshes/bunny.obj]

Each rep runs two new processes, one plain and one with the exported kernels, interleaved so
that they share the machine's load, both with a warm compilation cache (and a warm export
folder) from an untimed first run each. It checks that D_L, D_H and the threshold are the
same to the last bit, and writes ``benchmarks/results/aot_export.{json,md}``. It needs the
``flatbuffers`` package (``jax.export``'s serialization), which jaxmark does not depend on.

The cache key of an exported kernel here is the function's name, its argument shapes, dtypes
and static arguments, and JAX's version: enough for a measurement, not for a library, where it
must also change whenever the Python source of the kernel (or anything it calls) changes.
"""

from __future__ import annotations

import argparse
import functools
import hashlib
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _machine import cpu_model

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
KEY = "bench key 0"


def _exported(jitted, name: str, folder: str, n_dynamic: int | None = None):
    """jitted, but traced once ever: its jax.export module is kept in folder."""
    import jax
    from jax import export

    in_process = {}

    @functools.wraps(jitted)
    def call(*all_args, **static):
        args = all_args if n_dynamic is None else all_args[:n_dynamic]
        static_pos = () if n_dynamic is None else all_args[n_dynamic:]
        avals = tuple(
            (tuple(getattr(a, "shape", ())), str(getattr(a, "dtype", type(a).__name__)))
            for a in jax.tree.leaves(args)
        )
        spec = (name, avals, static_pos, sorted(static.items()), str(jax.tree.structure(args)))
        key = hashlib.sha256(repr((spec, jax.__version__)).encode()).hexdigest()[:24]
        fn = in_process.get(key)
        if fn is None:
            path = Path(folder) / f"{name}-{key}.jaxexport"
            if path.exists():
                exp = export.deserialize(bytearray(path.read_bytes()))
            else:
                exp = export.export(jitted)(*all_args, **static)
                path.parent.mkdir(parents=True, exist_ok=True)
                tmp = path.with_suffix(".tmp")
                tmp.write_bytes(exp.serialize())
                tmp.replace(path)
            fn = in_process[key] = jax.jit(exp.call)
        return fn(*args)

    return call


def child(mode: str, mesh_path: str, folder: str) -> None:
    t0 = time.perf_counter()
    import jaxmark
    from jaxmark._timings import Timings, since_process_start
    from jaxmark.scheme import detection_ratio, sampling, tail, watermark

    start_to_import = since_process_start()
    if mode == "export":
        from jax import export

        export.register_namedtuple_serialization(
            detection_ratio.DetectionStats, serialized_name="jaxmark.DetectionStats"
        )
        detection_ratio._detection_ratio = _exported(
            detection_ratio._detection_ratio, "detection_ratio", folder
        )
        tail._threshold_saddlepoint = _exported(
            tail._threshold_saddlepoint, "threshold_saddlepoint", folder
        )
        # The face quadrature is two kernels (its rule points, then their moments).
        sampling.face_points = _exported(sampling.face_points, "face_points", folder, n_dynamic=3)
        sampling.point_moments = _exported(
            sampling.point_moments, "point_moments", folder, n_dynamic=7
        )
    t_import = time.perf_counter() - t0
    tm = Timings().activate()
    with tm.phase("load"):
        mesh = jaxmark.load_mesh(mesh_path)
    with tm.phase("work"):
        det = watermark.detect(mesh, KEY)
    report = tm.report()
    print(json.dumps({
        "mode": mode, "start_to_imported_s": start_to_import, "import_s": t_import,
        "phases": report["phases"], "jax": report["jax"],
        "d_low": repr(det.d_low), "d_high": repr(det.d_high),
        "threshold_low": repr(det.threshold_low), "log10_pfa_low": repr(det.log10_pfa_low),
    }))  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--mesh", default=str(REPO.parent / "shared" / "meshes" / "bunny.obj"))
    ap.add_argument("--out", default=str(HERE / "results" / "aot_export.json"))
    ap.add_argument("--child", choices=("plain", "export"), help=argparse.SUPPRESS)
    ap.add_argument("--folder", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        return child(args.child, args.mesh, args.folder)
    rows = []
    with tempfile.TemporaryDirectory(prefix="jaxmark-aot-") as tmp:
        env = {k: v for k, v in os.environ.items() if not k.startswith(("JAX_", "XLA_"))}
        env["JAXMARK_CACHE_DIR"] = str(Path(tmp) / "xla")

        def run(mode):
            cmd = [sys.executable, __file__, "--child", mode, "--mesh", args.mesh,
                   "--folder", str(Path(tmp) / "export")]  # fmt: skip
            load = os.getloadavg()
            t0 = time.perf_counter()
            out = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=1800)
            wall = time.perf_counter() - t0
            if out.returncode != 0:
                raise SystemExit(f"{mode} failed:\n{out.stderr[-2000:]}")
            row = json.loads(out.stdout.strip().splitlines()[-1])
            row.update(wall_s=wall, load_average_before=load, load_average_after=os.getloadavg(),
                       cpu=cpu_model(), cores=os.cpu_count())  # fmt: skip
            return row

        for mode in ("plain", "export"):  # untimed: fill the cache and the export folder
            run(mode)
        for rep in range(args.reps):
            for mode in ("plain", "export"):
                row = run(mode)
                row["rep"] = rep
                rows.append(row)
                print(f"{mode} {rep}: {row['wall_s']:.2f} s, trace {row['jax']['trace_s']:.2f} "
                      f"lower {row['jax']['lower_s']:.2f} compile {row['jax']['compile_s']:.2f} "
                      f"(load {row['load_average_before'][0]:.1f})")  # fmt: skip
    fields = ("d_low", "d_high", "threshold_low", "log10_pfa_low")
    identical = len({tuple(r[f] for f in fields) for r in rows}) == 1
    summary = {}
    for mode in ("plain", "export"):
        rs = [r for r in rows if r["mode"] == mode]
        summary[mode] = {
            "wall_s": statistics.median(r["wall_s"] for r in rs),
            "work_s": statistics.median(r["phases"]["work"] for r in rs),
            **{k: statistics.median(r["jax"][k] for r in rs)
               for k in ("trace_s", "lower_s", "compile_s", "cache_read_s")},
        }  # fmt: skip
    record = {
        "benchmark": "aot_export",
        "mesh": args.mesh,
        "reps": args.reps,
        "bit_identical": identical,
        "summary": summary,
        "rows": rows,
        "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
        "command": " ".join(["python", "benchmarks/bench_aot_export.py", *sys.argv[1:]]),
    }
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(record, indent=1) + "\n")
    loads = [r["load_average_before"][0] for r in rows] + [r["load_average_after"][0] for r in rows]
    md = (
        "# Exported kernels (`jax.export`) against tracing in every new process\n\n"
        f"`detect` on {Path(args.mesh).name} in a new process, compilation cache warm, "
        f"{args.reps} reps interleaved, medians; load average {min(loads):.1f}-{max(loads):.1f} "
        f"({rows[0]['cores']} cores, {rows[0]['cpu']}); `{record['command']}`, {record['date']}."
        " The three largest kernels exported; the rest traced as usual.\n\n"
        "| | wall s | work s | trace s | lower s | compile or cache load s |\n"
        "|---|---:|---:|---:|---:|---:|\n"
        + "".join(
            f"| {mode} | {s['wall_s']:.2f} | {s['work_s']:.2f} | {s['trace_s']:.2f} | "
            f"{s['lower_s']:.2f} | {s['compile_s']:.2f} |\n"
            for mode, s in summary.items()
        )
        + f"\nD_L, D_H, threshold and log10 Pfa identical to the last bit: {identical}.\n"
    )
    out.with_suffix(".md").write_text(md)
    print(md)


if __name__ == "__main__":
    main()
