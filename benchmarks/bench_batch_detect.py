"""Benchmark: screening N suspects with one ``jaxmark detect`` process against N processes.

Makes N procedural suspects with the package's own mesh makers
(:mod:`jaxmark.mesh.zoo`), about ``--vertices`` vertices each, and writes them to a
temporary folder:

* marked ones: a few zoo shapes embedded with the key (default ``Params()``), each
  suspect one of them under a different random similarity (another file, the same
  connectivity: attacked copies of a marked model);
* unmarked ones: zoo shapes with their own tessellation (``jitter``, a seed each, a
  vertex count varied by up to 15%), so their connectivities all differ.

Then it times, wall clock from process start (``subprocess``, so imports, the loading
of the compiled kernels from the persistent cache, the mesh loading and the work all
count):

(a) ``python -m jaxmark detect FOLDER --key-file K`` (one process, one JSON line per
    suspect; the time of each line is recorded as it arrives, which gives the time
    per suspect after the first);
(b) ``python -m jaxmark detect FILE --key-file K --json`` once per suspect.

One untimed ``detect`` process runs first so that the persistent compilation cache is
warm for both (its time is reported as ``warmup_process_s``). The verdicts of (a) and
(b) are compared field by field. ``os.getloadavg()`` is recorded before and after: the
machine may be shared.

    .venv/bin/python benchmarks/bench_batch_detect.py [--n 20] [--vertices 10000]

writes ``benchmarks/results/batch_detect.json`` and ``benchmarks/results/batch_detect.md``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import jax
import numpy as np
from _machine import cpu_model

import jaxmark
from jaxmark import EmbeddingError, Mesh, Params, PatchError, embed, save_mesh
from jaxmark.attacks import random_similarity
from jaxmark.mesh.zoo import zoo_mesh

HERE = Path(__file__).resolve().parent
KEY = "bench key"  # takes the mark on the capsule and the torus at 10k vertices
MARKED_SHAPES = ("capsule", "torus", "c_shape")
PLAIN_SHAPES = ("capsule", "c_shape", "torus")
FORMATS = ("obj", "ply", "off")


def git_commit() -> str:
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"], capture_output=True, text=True, cwd=HERE, timeout=10
        )
        return out.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def make_suspects(folder: Path, n: int, vertices: int, params: Params) -> list[dict]:
    """Write n suspects into folder (names sorted = the batch's order); their truth."""
    n_marked = n // 2
    marked = []
    for name in MARKED_SHAPES:  # the first two that take the mark at this size
        if len(marked) >= min(2, n_marked):
            break
        v, f = zoo_mesh(name, n=vertices)
        t0 = time.perf_counter()
        try:
            m = embed(Mesh(vertices=v, faces=f), KEY, params)
        except (PatchError, EmbeddingError) as exc:
            print(f"  {name} ({len(v)} vertices) not embedded: {exc}")
            continue
        print(f"  embedded {name} ({len(v)} vertices) in {time.perf_counter() - t0:.1f} s")
        marked.append((name, np.asarray(m.vertices), np.asarray(m.faces)))
    if n_marked and not marked:
        raise SystemExit(f"no shape of {MARKED_SHAPES} takes the mark at {vertices} vertices")
    rng = np.random.default_rng(0)
    truth = []
    for i in range(n):
        fmt = FORMATS[i % len(FORMATS)]
        if i < n_marked:
            name, v, f = marked[i % len(marked)]
            v, f = random_similarity(v, f, seed=100 + i)
            kind = "marked"
        else:
            name = PLAIN_SHAPES[i % len(PLAIN_SHAPES)]
            n_i = int(vertices * rng.uniform(0.85, 1.15))
            v, f = zoo_mesh(name, n=n_i, jitter=0.3, seed=i)
            kind = "unmarked"
        path = folder / f"suspect{i:03d}-{kind}-{name}.{fmt}"
        save_mesh(Mesh(vertices=v, faces=f), path)
        truth.append({"path": str(path), "marked": kind == "marked", "vertices": len(v)})
    return truth


def run_timed(cmd: list[str]) -> tuple[float, int, list[tuple[float, str]], str]:
    """Run cmd; (wall s, exit status, [(s since start, stdout line)], stderr)."""
    with tempfile.TemporaryFile("w+") as err:  # a file, so that stderr never blocks stdout
        t0 = time.perf_counter()
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=err, text=True)
        lines = [(time.perf_counter() - t0, line.rstrip("\n")) for line in proc.stdout]
        rc = proc.wait()
        wall = time.perf_counter() - t0
        err.seek(0)
        return wall, rc, lines, err.read()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=20, help="number of suspects (half marked)")
    ap.add_argument("--vertices", type=int, default=10_000, help="about this many vertices each")
    ap.add_argument("--out", default=str(HERE / "results" / "batch_detect.json"))
    args = ap.parse_args()
    params = Params()
    load_before = os.getloadavg()
    with tempfile.TemporaryDirectory(prefix="jaxmark-batch-") as tmp:
        tmp = Path(tmp)
        folder = tmp / "suspects"
        folder.mkdir()
        keyfile = tmp / "key.txt"
        keyfile.write_text(KEY + "\n")
        print(f"making {args.n} suspects of ~{args.vertices} vertices in {folder}")
        t0 = time.perf_counter()
        truth = make_suspects(folder, args.n, args.vertices, params)
        setup_s = time.perf_counter() - t0
        base = [sys.executable, "-m", "jaxmark", "detect"]
        key_args = ["--key-file", str(keyfile)]

        warm_s, rc, _, err = run_timed([*base, truth[-1]["path"], *key_args, "--json"])
        assert rc == 0, err
        print(f"warm-up process: {warm_s:.2f} s")

        batch_s, rc, lines, err = run_timed([*base, str(folder), *key_args])
        assert rc == 0, err
        batch_rows = [json.loads(text) for _, text in lines]
        line_t = [t for t, _ in lines]
        print(f"(a) one process, {len(lines)} suspects: {batch_s:.2f} s")

        single_s, single_rows = [], []
        for item in truth:
            dt, rc, out, err = run_timed([*base, item["path"], *key_args, "--json"])
            assert rc == 0, err
            single_s.append(dt)
            single_rows.append(json.loads(out[0][1]))
        print(f"(b) {len(truth)} processes: {sum(single_s):.2f} s")
    load_after = os.getloadavg()

    assert [r["path"] for r in batch_rows] == [t["path"] for t in truth]
    same = all(
        {k: v for k, v in b.items() if k != "path"} == s
        for b, s in zip(batch_rows, single_rows, strict=True)
    )
    correct = sum(r["watermarked"] == t["marked"] for r, t in zip(batch_rows, truth, strict=True))
    gaps = np.diff(line_t)
    n = len(truth)
    record = {
        "benchmark": "batch_detect",
        "n_suspects": n,
        "n_marked": sum(t["marked"] for t in truth),
        "vertices_each": {
            "min": min(t["vertices"] for t in truth),
            "max": max(t["vertices"] for t in truth),
        },  # fmt: skip
        "params": "Params() (K=7, N_L=5, N_H=12, c=0.01, smoothed analysis)",
        "setup_s": setup_s,
        "warmup_process_s": warm_s,
        "batch": {
            "wall_s": batch_s,
            "suspects_per_s": n / batch_s,
            "first_line_s": line_t[0],
            "per_suspect_after_first_s": {
                "mean": (line_t[-1] - line_t[0]) / (n - 1) if n > 1 else math.nan,
                "median": float(np.median(gaps)) if n > 1 else math.nan,
                "min": float(gaps.min()) if n > 1 else math.nan,
                "max": float(gaps.max()) if n > 1 else math.nan,
            },
            "line_times_s": line_t,
        },
        "separate": {
            "wall_s": sum(single_s),
            "suspects_per_s": n / sum(single_s),
            "per_process_s": {
                "median": statistics.median(single_s),
                "min": min(single_s),
                "max": max(single_s),
            },  # fmt: skip
            "process_times_s": single_s,
        },
        "speedup": sum(single_s) / batch_s,
        "verdicts_identical": same,
        "verdicts_correct": f"{correct}/{n}",
        "load_average_before": load_before,
        "load_average_after": load_after,
        "machine": {
            "cpu": cpu_model(),
            "cores": os.cpu_count(),
            "python": sys.version.split()[0],
            "jax": jax.__version__,
            "platform": platform.platform(),
        },
        "jaxmark": jaxmark.__version__,
        "commit": git_commit(),
        "command": " ".join(["python", "benchmarks/bench_batch_detect.py", *sys.argv[1:]]),
        "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
    }
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(record, indent=2) + "\n")
    out.with_suffix(".md").write_text(markdown(record))
    print(markdown(record))


def markdown(r: dict) -> str:
    b, s = r["batch"], r["separate"]
    la, lb = r["load_average_before"], r["load_average_after"]
    after = b["per_suspect_after_first_s"]
    v = r["vertices_each"]
    return (
        f"# `jaxmark detect` on {r['n_suspects']} suspects: one process against one each\n\n"
        f"{r['n_suspects']} procedural suspects ({r['n_marked']} marked), {v['min']}-{v['max']} "
        f"vertices, {r['params']}; wall time from process start, persistent cache warm "
        f"(a first process took {r['warmup_process_s']:.1f} s). {r['machine']['cores']} cores "
        f"({r['machine']['cpu']}), load average {la[0]:.1f} / {la[1]:.1f} / {la[2]:.1f} before, "
        f"{lb[0]:.1f} / {lb[1]:.1f} / {lb[2]:.1f} after: a shared machine.\n\n"
        "| | wall (s) | suspects / s | per suspect (s) |\n"
        "|---|---:|---:|---:|\n"
        f"| (a) one process, `detect FOLDER` | {b['wall_s']:.1f} | {b['suspects_per_s']:.2f} | "
        f"{after['median']:.2f} median after the first ({b['first_line_s']:.1f} to the first) |\n"
        f"| (b) {r['n_suspects']} processes, `detect FILE --json` | {s['wall_s']:.1f} | "
        f"{s['suspects_per_s']:.2f} | {s['per_process_s']['median']:.2f} median a process |\n\n"
        f"Speed-up {r['speedup']:.1f}x; verdicts identical in (a) and (b): "
        f"{r['verdicts_identical']}; right verdicts {r['verdicts_correct']}. "
        f"`{r['command']}`, commit {r['commit'][:10]}, {r['date']}.\n"
    )


if __name__ == "__main__":
    main()
