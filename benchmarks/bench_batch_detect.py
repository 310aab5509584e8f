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

``--suite bunny`` makes the suspects from the shared Stanford bunny instead
(``../shared/meshes/bunny.obj``, 35,947 vertices): the bunny embedded with the key, the
original, and attacked copies of the marked one (uniform noise of several strengths and
seeds, Taubin smoothing, random similarities, quantization: the bunny's connectivity;
vertex reordering, simplification, cropping: a new connectivity each). ``--separate K``
times only the first K suspects as separate processes.

    .venv/bin/python benchmarks/bench_batch_detect.py [--n 20] [--vertices 10000]
        [--suite procedural|bunny] [--separate K]

adds its record to ``benchmarks/results/batch_detect.json`` (the earlier ones are kept)
and rewrites ``benchmarks/results/batch_detect.md`` from all of them.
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
from jaxmark import EmbeddingError, Mesh, Params, PatchError, embed, load_mesh, save_mesh
from jaxmark.attacks import (
    cropping,
    quantization,
    random_similarity,
    reordering,
    simplification,
    taubin_smoothing,
    uniform_noise,
)
from jaxmark.mesh.zoo import zoo_mesh

HERE = Path(__file__).resolve().parent
BUNNY = HERE.parent.parent / "shared" / "meshes" / "bunny.obj"
KEY = "bench key"  # takes the mark on the capsule and the torus at 10k vertices
BUNNY_KEY = "bench key 0"  # bench_scheme.py's first key: embeds the bunny
# The bunny suite: (label, attack on the marked bunny or None, its arguments); "original"
# is the unmarked bunny. The first 15 keep the bunny's connectivity.
BUNNY_SUSPECTS = (
    ("marked", None, {}),
    ("original", None, {}),
    *((f"noise {p}% seed {s}", uniform_noise, {"percent": p, "seed": s})
      for p in (0.05, 0.1, 0.2, 0.3) for s in (1, 2)),
    ("taubin 2", taubin_smoothing, {"iterations": 2}),
    ("taubin 5", taubin_smoothing, {"iterations": 5}),
    *((f"similarity seed {s}", random_similarity, {"seed": s}) for s in (1, 2, 3)),
    ("quantization 11 bits", quantization, {"bits": 11}),
    ("noise 0.5% seed 1", uniform_noise, {"percent": 0.5, "seed": 1}),
    ("reordering", reordering, {"seed": 1}),
    ("simplification 20%", simplification, {"reduction": 0.2, "seed": 1}),
    ("cropping 10%", cropping, {"fraction": 0.1, "seed": 1}),
)  # fmt: skip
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


def make_bunny_suspects(folder: Path, n: int, params: Params) -> list[dict]:
    """Write n suspects made from the bunny into folder (sorted names = batch order)."""
    original = load_mesh(BUNNY)
    t0 = time.perf_counter()
    marked = embed(original, BUNNY_KEY, params)
    print(f"  embedded the bunny ({original.n_vertices} vertices) in "
          f"{time.perf_counter() - t0:.1f} s")  # fmt: skip
    mv, mf = np.asarray(marked.vertices), np.asarray(marked.faces)
    truth = []
    for i in range(n):
        label, attack, kwargs = BUNNY_SUSPECTS[i % len(BUNNY_SUSPECTS)]
        if label == "original":
            v, f = np.asarray(original.vertices), np.asarray(original.faces)
        elif attack is None:
            v, f = mv, mf
        else:
            v, f = attack(mv, mf, **kwargs)
        fmt = FORMATS[i % len(FORMATS)]
        slug = label.replace(" ", "-").replace("%", "pc")
        path = folder / f"suspect{i:03d}-{slug}.{fmt}"
        save_mesh(Mesh(vertices=v, faces=f), path)
        same = len(v) == len(mv) and len(f) == len(mf) and np.array_equal(f, mf)
        truth.append({
            "path": str(path), "label": label, "marked": label != "original",
            "vertices": len(v), "same_connectivity_as_marked": bool(same),
        })  # fmt: skip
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
    ap.add_argument(
        "--suite", choices=("procedural", "bunny"), default="procedural",
        help="procedural zoo shapes (default) or the shared bunny and attacked copies",
    )  # fmt: skip
    ap.add_argument(
        "--separate", type=int, help="time only the first K suspects as separate processes"
    )
    ap.add_argument(
        "--analysis", choices=("smoothed", "surface"), default="smoothed",
        help="the analysis of Params (embedding the suspects and detecting them)",
    )  # fmt: skip
    ap.add_argument("--out", default=str(HERE / "results" / "batch_detect.json"))
    ap.add_argument(
        "--markdown-only", action="store_true", help="only rewrite the .md from the .json"
    )
    args = ap.parse_args()
    if args.markdown_only:
        write_markdown(Path(args.out), json.loads(Path(args.out).read_text())["records"])
        return
    params = Params(analysis=args.analysis)
    key = BUNNY_KEY if args.suite == "bunny" else KEY
    if args.suite == "bunny" and not BUNNY.exists():
        raise SystemExit(f"{BUNNY} not found")
    load_before = os.getloadavg()
    with tempfile.TemporaryDirectory(prefix="jaxmark-batch-") as tmp:
        tmp = Path(tmp)
        folder = tmp / "suspects"
        folder.mkdir()
        keyfile = tmp / "key.txt"
        keyfile.write_text(key + "\n")
        t0 = time.perf_counter()
        if args.suite == "bunny":
            print(f"making {args.n} suspects from {BUNNY} in {folder}")
            truth = make_bunny_suspects(folder, args.n, params)
        else:
            print(f"making {args.n} suspects of ~{args.vertices} vertices in {folder}")
            truth = make_suspects(folder, args.n, args.vertices, params)
        setup_s = time.perf_counter() - t0
        base = [sys.executable, "-m", "jaxmark", "detect"]
        key_args = ["--key-file", str(keyfile), "--analysis", args.analysis]

        warm_s, rc, _, err = run_timed([*base, truth[-1]["path"], *key_args, "--json"])
        assert rc == 0, err
        print(f"warm-up process: {warm_s:.2f} s")

        load_batch = os.getloadavg()
        batch_s, rc, lines, err = run_timed([*base, str(folder), *key_args])
        assert rc == 0, err
        batch_rows = [json.loads(text) for _, text in lines]
        line_t = [t for t, _ in lines]
        print(f"(a) one process, {len(lines)} suspects: {batch_s:.2f} s")
        load_batch_after = os.getloadavg()

        single_s, single_rows = [], []
        for item in truth[: args.separate]:
            dt, rc, out, err = run_timed([*base, item["path"], *key_args, "--json"])
            assert rc == 0, err
            single_s.append(dt)
            single_rows.append(json.loads(out[0][1]))
        print(f"(b) {len(single_s)} processes: {sum(single_s):.2f} s")
    load_after = os.getloadavg()

    assert [r["path"] for r in batch_rows] == [t["path"] for t in truth]
    same = all(
        {k: v for k, v in b.items() if k != "path"} == s
        for b, s in zip(batch_rows, single_rows, strict=False)
    )
    correct = sum(
        r.get("watermarked") == t["marked"] for r, t in zip(batch_rows, truth, strict=True)
    )
    gaps = np.diff(line_t)
    n = len(truth)
    n_sep = len(single_s)
    record = {
        "benchmark": "batch_detect",
        "suite": args.suite,
        "n_suspects": n,
        "n_marked": sum(t["marked"] for t in truth),
        "vertices_each": {
            "min": min(t["vertices"] for t in truth),
            "max": max(t["vertices"] for t in truth),
        },  # fmt: skip
        "params": f"Params(analysis={args.analysis!r}) (K=7, N_L=5, N_H=12, c=0.01)",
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
            "load_average_before": load_batch,
            "load_average_after": load_batch_after,
        },
        "separate": {
            "n_processes": n_sep,
            "wall_s": sum(single_s),
            "suspects_per_s": n_sep / sum(single_s) if n_sep else math.nan,
            "per_process_s": {
                "median": statistics.median(single_s) if n_sep else math.nan,
                "min": min(single_s, default=math.nan),
                "max": max(single_s, default=math.nan),
            },  # fmt: skip
            "process_times_s": single_s,
        },
        # n separate processes against one: their sum, or the median times n when only
        # the first --separate were timed
        "speedup": (sum(single_s) if n_sep == n else statistics.median(single_s) * n) / batch_s
        if n_sep
        else math.nan,
        "verdicts_identical": same,
        "verdicts_correct": f"{correct}/{n}",
        "suspects": [
            {
                **{k: v for k, v in t.items() if k != "path"},
                "file": Path(t["path"]).name,
                "line_s": lt,
                "since_previous_s": lt - (line_t[i - 1] if i else 0.0),
                **{k: r.get(k) for k in ("watermarked", "d_low", "n_patches", "error") if k in r},
            }
            for i, (t, r, lt) in enumerate(zip(truth, batch_rows, line_t, strict=True))
        ],  # fmt: skip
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
    records = []
    if out.exists():
        old = json.loads(out.read_text())
        records = old["records"] if "records" in old else [old]  # one record before
    records.append(record)
    out.write_text(json.dumps({"benchmark": "batch_detect", "records": records}, indent=2) + "\n")
    write_markdown(out, records)
    print(markdown(record))


def write_markdown(out: Path, records: list[dict]) -> None:
    out.with_suffix(".md").write_text(
        "# `jaxmark detect` on many suspects: one process against one each\n\n"
        "Written by `python benchmarks/bench_batch_detect.py`; every record it has made, "
        "oldest first.\n" + "".join("\n" + markdown(r) for r in records)
    )


def markdown(r: dict) -> str:
    b, s = r["batch"], r["separate"]
    la, lb = r["load_average_before"], r["load_average_after"]
    after = b["per_suspect_after_first_s"]
    v = r["vertices_each"]
    suite = r.get("suite", "procedural")
    what = (
        f"{r['n_suspects']} suspects made from the bunny ({r['n_marked']} from the marked bunny: "
        "itself and attacked copies; 1 the original)"
        if suite == "bunny"
        else f"{r['n_suspects']} procedural suspects ({r['n_marked']} marked)"
    )
    n_sep = s.get("n_processes", r["n_suspects"])
    parts = [
        f"## {suite}: {r['n_suspects']} suspects, {r['date']}\n\n"
        f"{what}, {v['min']}-{v['max']} vertices, {r['params']}; wall time from process start, "
        f"persistent cache warm (a first process took {r['warmup_process_s']:.1f} s). "
        f"{r['machine']['cores']} cores ({r['machine']['cpu']}), load average {la[0]:.1f} / "
        f"{la[1]:.1f} / {la[2]:.1f} before, {lb[0]:.1f} / {lb[1]:.1f} / {lb[2]:.1f} after: a "
        "shared machine.\n\n"
        "| | wall (s) | suspects / s | per suspect (s) |\n"
        "|---|---:|---:|---:|\n"
        f"| (a) one process, `detect FOLDER` | {b['wall_s']:.1f} | {b['suspects_per_s']:.2f} | "
        f"{after['median']:.2f} median after the first (mean {after['mean']:.2f}, "
        f"{after['min']:.2f}-{after['max']:.2f}; {b['first_line_s']:.1f} to the first) |\n"
    ]
    if n_sep:
        parts.append(
            f"| (b) {n_sep} processes, `detect FILE --json` | {s['wall_s']:.1f} | "
            f"{s['suspects_per_s']:.2f} | {s['per_process_s']['median']:.2f} median a process |\n"
        )
    missed = [
        t.get("label", t["file"])
        for t in r.get("suspects", ())
        if t.get("watermarked") != t["marked"]
    ]
    speed = f"Speed-up {r['speedup']:.1f}x" if n_sep else "No separate processes timed"
    if n_sep and n_sep < r["n_suspects"]:
        speed += f" (the median process times {r['n_suspects']}, against (a))"
    parts.append(
        f"\n{speed}; verdicts identical in (a) and (b)"
        + (f" (the {n_sep} timed)" if n_sep < r["n_suspects"] else "")
        + f": {r['verdicts_identical']}; "
        f"verdicts that match how the suspect was made: {r['verdicts_correct']}"
        + (f" (not: {', '.join(missed)})" if missed else "")
        + f". `{r['command']}`, commit {r['commit'][:10]}.\n"
    )
    if r.get("suspects"):
        parts.append(
            "\n| suspect | vertices | connectivity | s since the previous line | "
            "watermarked | D_L |\n|---|---:|---|---:|---|---:|\n"
        )
        for t in r["suspects"]:
            same = t.get("same_connectivity_as_marked")
            conn = "" if same is None else "the marked bunny's" if same else "new"
            d = t.get("d_low")
            parts.append(
                f"| {t.get('label', t['file'])} | {t['vertices']} | {conn} | "
                f"{t['since_previous_s']:.2f} | {t.get('watermarked', t.get('error'))} | "
                f"{'' if d is None else f'{d:.4f}'} |\n"
            )
    return "".join(parts)


if __name__ == "__main__":
    main()
