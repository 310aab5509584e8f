"""Benchmark: ``jaxmark embed`` / ``jaxmark detect`` as a new process, from process start.

A user runs each command as a new process, so its wall time includes the interpreter's
start, the imports (JAX, NumPy, trimesh, jaxmark), the compilation of the JAX kernels or
their load from the persistent compilation cache, the mesh load, the work and the save.
This script runs, each as a new process (``subprocess``; the wall clock runs from just
before the process is started to its exit):

* ``python -m jaxmark detect bunny.obj --key K`` and ``python -m jaxmark embed bunny.obj
  OUT --key K``, on the shared Stanford bunny (35,947 vertices);
* the same on the package's own default mesh, the procedural blob of ``jaxmark demo``
  (``bumpy_blob(subdivisions=5)``, 10,242 vertices, written to a temporary OBJ; detect
  runs on the embedded copy), and ``python -m jaxmark demo`` itself (the README's first
  command: one embedding and four detections);
* ``python -c "import jaxmark.cli"`` and ``python -c "import jax"``: what the imports
  alone cost.

Each command is timed ``--reps`` times with an empty compilation cache
(``JAXMARK_CACHE_DIR`` a new folder each time: a first-ever run), then ``--reps`` times
with the cache the last of those filled (warm). Where the command line has ``--timings``,
its stderr line splits each run into the start and imports, the command's own imports, the
load, the work (and within it JAX's tracing, lowering, compilation or cache load) and the
save. ``os.getloadavg()`` is recorded before and after every run, and each record carries
the CPU model: the machine may be shared, so medians are reported.

    python benchmarks/bench_cold_start.py [--reps 3] [--label after] [--src DIR]
        [--only detect-bunny,embed-bunny,detect-blob,embed-blob,demo,imports]

``--src DIR`` measures the jaxmark found in DIR (e.g. a ``git worktree`` of an older
commit) instead of this checkout. The results of each ``--label`` are kept side by side in
``benchmarks/results/cold_start.json``, and ``cold_start.md`` is rewritten from all of them.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _machine import cpu_model

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
SHARED = REPO.parent / "shared" / "meshes"
KEY = "bench key 0"  # bench_scheme.py's first key: embeds the bunny and the blob
SCENARIOS = ("detect-bunny", "embed-bunny", "detect-blob", "embed-blob", "demo", "imports")
TIMINGS_PREFIX = "jaxmark timings: "


def git_commit(cwd: Path) -> str:
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"], capture_output=True, text=True, cwd=cwd, timeout=10
        )
        return out.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def run(cmd: list[str], env: dict, cwd: Path) -> dict:
    """Run cmd as a new process; its wall time, exit status, output and timings line."""
    load_before = os.getloadavg()
    t0 = time.perf_counter()
    out = subprocess.run(cmd, env=env, cwd=cwd, capture_output=True, text=True, timeout=1800)
    wall = time.perf_counter() - t0
    timings = None
    for line in out.stderr.splitlines():
        if line.startswith(TIMINGS_PREFIX):
            timings = json.loads(line[len(TIMINGS_PREFIX) :])
    if out.returncode != 0:  # recorded (its time still counts), not fatal
        print(f"{' '.join(cmd)} failed ({out.returncode}): {out.stderr.strip()[-300:]}")
    return {
        "wall_s": wall,
        "rc": out.returncode,
        "stdout": out.stdout.strip().splitlines() or out.stderr.strip().splitlines()[-1:],
        "timings": timings,
        "load_average_before": load_before,
        "load_average_after": os.getloadavg(),
        "cpu": cpu_model(),
        "cores": os.cpu_count(),
    }


def median(xs):
    xs = [x for x in xs if x is not None]
    return statistics.median(xs) if xs else None


def _source(spec: str, default_label: str) -> tuple[str, Path]:
    label, sep, folder = spec.partition("=")
    return (label, Path(folder).resolve()) if sep else (default_label, Path(spec).resolve())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--reps", type=int, default=3, help="runs of each command in each state")
    ap.add_argument("--label", default="current", help="name of this set of results")
    ap.add_argument(
        "--src", action="append",
        help="folder holding the jaxmark to measure (default this checkout); LABEL=DIR, "
        "repeated, measures several, interleaved run by run so that they share the load",
    )  # fmt: skip
    ap.add_argument("--only", default=",".join(SCENARIOS), help="scenarios, comma-separated")
    ap.add_argument("--out", default=str(HERE / "results" / "cold_start.json"))
    ap.add_argument(
        "--markdown-only", action="store_true", help="only rewrite the .md from the .json"
    )
    ap.add_argument("--notes", help="what the figures say: kept in the .json, shown in the .md")
    ap.add_argument(
        "--analysis", choices=("smoothed", "surface"),
        help="pass --analysis to every embed and detect command (default: the CLI's)",
    )  # fmt: skip
    args = ap.parse_args()
    out = Path(args.out)
    if args.markdown_only:
        data = json.loads(out.read_text())
        if args.notes:
            data["notes"] = args.notes
            out.write_text(json.dumps(data, indent=1) + "\n")
        out.with_suffix(".md").write_text(markdown(data))
        return
    sources = [_source(spec, args.label) for spec in (args.src or [str(REPO)])]
    only = [s.strip() for s in args.only.split(",") if s.strip()]
    for s in only:
        if s not in SCENARIOS:
            raise SystemExit(f"unknown scenario {s!r}; one of {', '.join(SCENARIOS)}")
    bunny = SHARED / "bunny.obj"
    if any(s.endswith("bunny") for s in only) and not bunny.exists():
        raise SystemExit(f"{bunny} not found")

    py = [sys.executable]
    clean = {k: v for k, v in os.environ.items() if not k.startswith(("JAX", "XLA"))}
    envs, timing_flags = {}, {}
    for label, src in sources:
        envs[label] = {**clean, "PYTHONPATH": str(src)}
        probe = subprocess.run(
            [*py, "-c", "import jaxmark, sys; print(jaxmark.__file__)"],
            env={**envs[label], "JAXMARK_CACHE_DIR": "off"}, cwd=src, capture_output=True,
            text=True,
        )  # fmt: skip
        assert probe.returncode == 0, probe.stderr
        help_text = subprocess.run(
            [*py, "-m", "jaxmark", "detect", "--help"],
            env={**envs[label], "JAXMARK_CACHE_DIR": "off"}, cwd=src, capture_output=True,
            text=True,
        ).stdout  # fmt: skip
        timing_flags[label] = ["--timings"] if "--timings" in help_text else []
        print(f"{label}: {probe.stdout.strip()} (--timings: {bool(timing_flags[label])})")

    records = {label: [] for label, _ in sources}
    with tempfile.TemporaryDirectory(prefix="jaxmark-cold-") as tmp:
        tmp = Path(tmp)
        blob = tmp / "blob.obj"
        subprocess.run(
            [*py, "-c", "import sys, jaxmark; v, f = jaxmark.bumpy_blob(subdivisions=5); "
             "jaxmark.save_mesh(jaxmark.Mesh(vertices=v, faces=f), sys.argv[1])", str(blob)],
            env={**envs[sources[0][0]], "JAXMARK_CACHE_DIR": "off"}, cwd=sources[0][1],
            check=True,
        )  # fmt: skip
        jm = [*py, "-m", "jaxmark"]
        key = ["--key", KEY]
        commands = {
            "embed-blob": [*jm, "embed", str(blob), str(tmp / "blob-marked.obj"), *key,
                           "--overwrite"],
            "detect-blob": [*jm, "detect", str(tmp / "blob-marked.obj"), *key],
            "embed-bunny": [*jm, "embed", str(bunny), str(tmp / "bunny-marked.obj"), *key,
                            "--overwrite"],
            "detect-bunny": [*jm, "detect", str(bunny), *key],
            "demo": [*jm, "demo"],
            "imports": None,
        }  # fmt: skip
        if args.analysis:
            for name, cmd in commands.items():
                if cmd is not None and name != "demo":
                    cmd += ["--analysis", args.analysis]
        if "detect-blob" in only and "embed-blob" not in only:
            only.insert(0, "embed-blob")  # detect-blob reads what embed-blob writes
        for name in (s for s in commands if s in only):
            if name == "imports":
                for what, code in (("import jaxmark.cli", "import jaxmark.cli"),
                                   ("import jax", "import jax"), ("python", "pass")):  # fmt: skip
                    for rep in range(args.reps):
                        for label, src in sources:
                            env = {**envs[label], "JAXMARK_CACHE_DIR": str(tmp / "cache-imports")}
                            r = run([*py, "-c", code], env, src)
                            records[label].append({
                                "scenario": f"imports: {what}", "cache": "-", "rep": rep,
                                "command": f'python -c "{code}"', **r,
                            })  # fmt: skip
                            print(f"{label} {what}: {r['wall_s']:.2f} s")
                continue
            shown = " ".join(
                ["python -m jaxmark", *(Path(c).name if c.startswith(str(tmp)) else c
                                        for c in commands[name][3:])]
            ).replace(str(SHARED) + "/", "")  # fmt: skip
            cache = {}
            for state in ("cold", "warm"):
                for rep in range(args.reps):
                    for label, src in sources:
                        if state == "cold":  # a new, empty folder
                            cache[label] = tmp / f"cache-{label}-{name}-{rep}"
                        env = {**envs[label], "JAXMARK_CACHE_DIR": str(cache[label])}
                        r = run([*commands[name], *timing_flags[label]], env, src)
                        r["cache_entries_after"] = (
                            len(list(cache[label].glob("*"))) if cache[label].exists() else 0
                        )
                        records[label].append({"scenario": name, "cache": state, "rep": rep,
                                               "command": shown, **r})  # fmt: skip
                        t = r["timings"] or {}
                        print(
                            f"{label} {name} {state} {rep}: {r['wall_s']:.2f} s "
                            f"(load {r['load_average_before'][0]:.1f}) "
                            f"{json.dumps(t.get('phases', {}))} | {r['stdout'][-1][:90]}"
                        )

    out.parent.mkdir(parents=True, exist_ok=True)
    data = json.loads(out.read_text()) if out.exists() else {"runs": {}}
    for label, src in sources:
        data["runs"][label] = {
            "label": label,
            "src": str(src),
            "commit": git_commit(src),
            "reps": args.reps,
            "interleaved_with": [other for other, _ in sources if other != label],
            "machine": {
                "cpu": cpu_model(),
                "cores": os.cpu_count(),
                "python": sys.version.split()[0],
                "platform": platform.platform(),
            },
            "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
            "command": " ".join(["python", "benchmarks/bench_cold_start.py", *sys.argv[1:]]),
            "records": records[label],
        }
    out.write_text(json.dumps(data, indent=1) + "\n")
    out.with_suffix(".md").write_text(markdown(data))
    print(markdown(data))


def _result(lines: list[str]) -> tuple[str, ...]:
    """What a command printed, less its own timings (``..., 5.1 s``)."""
    return tuple(re.sub(r"\b[0-9.]+ s\b", "_ s", line) for line in lines)


def _exit(row: dict) -> str:
    return f" (exit {row['exit_status']})" if row["exit_status"] else ""


def _fmt(x, digits=2):
    return "" if x is None else f"{x:.{digits}f}"


def summarize(records: list[dict]) -> list[dict]:
    """One row per (scenario, cache state): medians over the reps."""
    rows = []
    keys = []
    for r in records:
        k = (r["scenario"], r["cache"])
        if k not in keys:
            keys.append(k)
    for k in keys:
        rs = [r for r in records if (r["scenario"], r["cache"]) == k]
        ts = [r["timings"] for r in rs if r["timings"]]

        def tmed(get, ts=ts):
            return median([get(t) for t in ts]) if ts else None

        def phase(name):
            return lambda t: t["phases"].get(name)

        rows.append({
            "scenario": k[0], "cache": k[1], "command": rs[0]["command"],
            "n": len(rs),
            "wall_s": median([r["wall_s"] for r in rs]),
            "wall_min_s": min(r["wall_s"] for r in rs),
            "wall_max_s": max(r["wall_s"] for r in rs),
            "start_to_main_s": tmed(lambda t: t.get("start_to_main_s")),
            "import_s": tmed(phase("import")),
            "load_s": tmed(phase("load")),
            "work_s": tmed(phase("work")),
            "save_s": tmed(lambda t: t["phases"].get("save", t["phases"].get("output"))),
            "trace_s": tmed(lambda t: t["jax"]["trace_s"]),
            "lower_s": tmed(lambda t: t["jax"]["lower_s"]),
            "compile_s": tmed(lambda t: t["jax"]["compile_s"]),
            "cache_read_s": tmed(lambda t: t["jax"]["cache_read_s"]),
            "compiles": tmed(lambda t: t["jax"]["compiles"]),
            "cache_hits": tmed(lambda t: t["jax"]["cache_hits"]),
            # jaxmark.kernel_cache's executables (neither traced, lowered nor in JAX's cache)
            "executables_loaded": tmed(lambda t: t["jax"].get("executables_loaded", 0)),
            "executables_load_s": tmed(lambda t: t["jax"].get("executables_load_s", 0.0)),
            "load_average": [min(r["load_average_before"][0] for r in rs),
                             max(r["load_average_after"][0] for r in rs)],
            "results_identical": len({_result(r["stdout"]) for r in rs}) == 1,
            "exit_status": max(r["rc"] for r in rs),
            "result": rs[0]["stdout"][-1] if rs[0]["stdout"] else "",
        })  # fmt: skip
    return rows


def markdown(data: dict) -> str:
    parts = [
        "# `jaxmark` as a new process: wall time from process start\n\n"
        "Written by `python benchmarks/bench_cold_start.py`. Each command is a new process "
        "(`python -m jaxmark ...`); *cold* is a first-ever run (an empty compilation cache, "
        "`JAXMARK_CACHE_DIR` a new folder), *warm* a run with the cache the previous run "
        "filled. Medians over the reps (min-max in brackets). The split comes from the "
        "command's `--timings` line where it has one: *start* = the interpreter's start and "
        "the imports up to the command line's `main`, then the command's own imports, the "
        "mesh load, the work (of which JAX's tracing, lowering to StableHLO, and XLA's "
        "compilation or the cache's load) and the save or print. Load average: the 1-minute "
        "figure, lowest before and highest after the runs of a row (a shared 2-core "
        "machine).\n"
    ]
    if data.get("notes"):
        parts.append("\n" + data["notes"].strip() + "\n")
    for label, run_record in data["runs"].items():
        m = run_record["machine"]
        parts.append(
            f"\n## {label}\n\ncommit {run_record['commit'][:10]}, {run_record['date']}, "
            + (
                f"interleaved run by run with {', '.join(run_record['interleaved_with'])}, "
                if run_record.get("interleaved_with")
                else ""
            )  # fmt: skip
            + f"{m['cores']} cores ({m['cpu']}), Python {m['python']}; `{run_record['command']}`"
            "\n\n| command | cache | wall s | start s | import s | load s | work s | "
            "(trace / lower / compile s, compiles; executables read s, count) | save s | load avg "
            "| same result |\n"
            "|---|---|---:|---:|---:|---:|---:|---|---:|---|---|\n"
        )
        for r in summarize(run_record["records"]):
            jx = (
                f"{_fmt(r['trace_s'])} / {_fmt(r['lower_s'])} / {_fmt(r['compile_s'])}, "
                f"{r['compiles']:.0f}; {_fmt(r.get('executables_load_s') or 0.0)}, "
                f"{r.get('executables_loaded') or 0:.0f}"
                if r["trace_s"] is not None
                else ""
            )
            parts.append(
                f"| `{r['command']}` | {r['cache']} | {_fmt(r['wall_s'])} "
                f"({_fmt(r['wall_min_s'])}-{_fmt(r['wall_max_s'])}) | "
                f"{_fmt(r['start_to_main_s'])} | {_fmt(r['import_s'])} | {_fmt(r['load_s'])} | "
                f"{_fmt(r['work_s'])} | {jx} | {_fmt(r['save_s'])} | "
                f"{r['load_average'][0]:.1f}-{r['load_average'][1]:.1f} | "
                f"{'yes' if r['results_identical'] else 'NO'}{_exit(r)} |\n"
            )
        results = {r["scenario"]: r["result"] for r in summarize(run_record["records"])}
        for name in ("detect-bunny", "detect-blob"):
            if name in results:
                parts.append(f"\n{name} prints: `{results[name]}`\n")
    return "".join(parts)


if __name__ == "__main__":
    main()
