"""The paper's Tables I and II on the four shared meshes, with ``jaxmark.evaluate``.

    .venv/bin/python benchmarks/bench_tables.py     # full run: 10 trials, 10 wrong keys
    .venv/bin/python benchmarks/bench_tables.py --label smoke-fandisk --meshes fandisk.obj \\
        --attacks A,B,E,H --trials 2 --wrong-keys 20                 # a smoke run

Writes into ``benchmarks/results/tables/<label>/`` what ``jaxmark evaluate``
writes (``tables.md``, ``summary.json``, ``timings.md``, ``plots/``, and the
resumable ``records.jsonl`` with its ``cache/``, which are not committed), and
beside them ``README.md``: the counts per cell (trials, wrong keys, batch
sequences, embeddings per strength), the machine (CPU, cores, memory, load
average before and after), the wall time, the tables, the measured seconds,
and an estimate of a full run from them (``--plan-*``), on this machine's
cores and on a cluster.

Cost, measured on the shared 2-core machine at load average 8-10 (see
``results/tables/smoke-fandisk`` and ``results/tables/timing-probe``): the
default run (10 trials x 11 attacks, 10 wrong keys and 1000 batch sequences
per trial, 10 embeddings at each of 3 strengths) is about 14 CPU hours, igea
two thirds of it: some 7 h on the 2 cores at that load (less on an idle
machine), about 15 min on 64 workers (a trial's critical path, the igea
embedding then its slowest attack, is about 8 min).

Interrupt it at any time and run the same command again: it resumes. The
meshes come from ``../shared/meshes`` (``--shared``); when that folder is
absent the script says so and exits 0. ``--scheduler HOST:PORT`` runs the
trials on a Dask cluster instead of local processes.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shlex
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "meshes"
PAPER_MESHES = "horse.ply,igea.ply,bunny.obj,fandisk.obj"


def machine() -> dict:
    """CPU model, cores, memory, OS and versions (the figures depend on all of them)."""
    import jax

    import jaxmark

    cpu = "unknown"
    try:
        with open("/proc/cpuinfo") as fh:
            cpu = next(
                (ln.split(":", 1)[1].strip() for ln in fh if ln.startswith("model name")), cpu
            )
    except OSError:
        pass
    mem = None
    try:
        with open("/proc/meminfo") as fh:
            kb = next(int(ln.split()[1]) for ln in fh if ln.startswith("MemTotal"))
        mem = round(kb / 2**20, 1)
    except (OSError, StopIteration):
        pass
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "memory_gib": mem,
        "platform": platform.platform(),
        "python": platform.python_version(),
        "jax": jax.__version__,
        "jaxmark": jaxmark.__version__,
    }


def code_version() -> dict:
    """The commit and the files under jaxmark/ that differ from it (a shared tree)."""
    import subprocess

    def git(*a):
        try:
            return subprocess.run(["git", *a], cwd=ROOT, capture_output=True, text=True,
                                  timeout=30).stdout  # fmt: skip
        except (OSError, subprocess.SubprocessError):
            return ""

    status = git("status", "--porcelain", "--", "jaxmark").splitlines()
    dirty = [ln.split(maxsplit=1)[1] for ln in status if ln.strip()]
    return {"commit": git("rev-parse", "--short", "HEAD").strip() or "unknown", "dirty": dirty}


def estimate(timings: dict, plan: dict, cores: int) -> list[str]:
    """Markdown lines: the cost of a run of ``plan`` counts from the measured medians.

    Per mesh, CPU seconds = trials x (embed x strengths) [Table II embeddings,
    the main strength's among them] + trials x attacks x (one attack trial
    with ``plan["wrong_keys"]`` wrong keys); the wall time on P workers is at
    least CPU / P and at least one trial's critical path (embed, then its
    slowest attack job).
    """
    lines = [
        f"Plan: {plan['trials']} trials, {plan['attacks']} attacks, {plan['wrong_keys']} wrong "
        f"keys and {plan['h0_sequences']} batch sequences per trial, {plan['mrms_trials']} "
        f"embeddings at each of {plan['strengths']} strengths.",
        "",
        "| mesh | embed s | attack trial s (plan's M) | CPU hours |",
        "|---|---|---|---|",
    ]
    total = 0.0
    path = 0.0
    for mesh, t in timings.items():
        emb = t.get("embed_main_s")
        if emb is None or t.get("attack_trial_s") is None:
            continue
        fixed = t["attack_trial_s"] - (t.get("wrong_keys_s") or 0.0)
        per_attack = fixed + plan["wrong_keys"] * (t.get("wrong_key_s") or 0.0)
        n_emb = max(plan["trials"], plan["mrms_trials"]) + plan["mrms_trials"] * (
            plan["strengths"] - 1
        )
        cpu = n_emb * (emb + (t.get("mrms_s") or 0.0)) + (
            plan["trials"] * plan["attacks"] * per_attack
        )
        total += cpu
        path = max(path, emb + per_attack)
        lines.append(f"| {mesh} | {emb:.1f} | {per_attack:.1f} | {cpu / 3600:.2f} |")
    if total == 0:
        return lines + ["", "(no timings measured)"]
    lines.append("")
    for p in sorted({cores, 16, 64, 256}):
        wall = max(total / p, path)
        lines.append(f"- {p} workers: about {wall / 3600:.2f} h wall")
    lines.append(
        f"- total {total / 3600:.1f} CPU hours; one trial's critical path {path / 60:.1f} min"
    )
    return lines


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--shared", default=str(SHARED), help="folder of the reference meshes")
    ap.add_argument("--meshes", default=PAPER_MESHES, help="file names in --shared")
    ap.add_argument("--attacks", default="paper")
    ap.add_argument("--analysis", default="smoothed", help="Params.analysis: smoothed or surface")
    ap.add_argument("--strength", type=float, help="Table I's c (default: Params' 0.01)")
    ap.add_argument("--lattice-floor", type=float, default=0.0, help="Params.lattice_floor u0")
    ap.add_argument("--lattice-ceiling", type=float, default=0.0, help="Params.lattice_ceiling U1")
    ap.add_argument("--no-high-band", action="store_true", help="Params(high_band=False)")
    ap.add_argument("--compensation", type=float, default=1.0, help="Params.compensation alpha")
    ap.add_argument("--layout-forks", type=int, default=0, help="Params.layout_forks")
    ap.add_argument("--trials", type=int, default=10)
    ap.add_argument("--wrong-keys", type=int, default=10)
    ap.add_argument("--h0-sequences", type=int, default=1000)
    ap.add_argument("--mrms-trials", type=int, default=None, help="default: --trials")
    ap.add_argument("--strengths", default="0.003,0.006,0.01")
    ap.add_argument("--mrms-samples", type=int, default=100_000)
    ap.add_argument("--workers", type=int, default=0, help="0: one per core")
    ap.add_argument("--scheduler", help="Dask scheduler address")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--label", default="full", help="results go to benchmarks/results/tables/LABEL")
    ap.add_argument("--out", help="another output folder than benchmarks/results/tables/LABEL")
    ap.add_argument("--note", default="", help="a line for the README (e.g. 'smoke run')")
    ap.add_argument("--plan-trials", type=int, help="estimate for: trials (default --trials)")
    ap.add_argument("--plan-wrong-keys", type=int, help="... wrong keys (default --wrong-keys)")
    ap.add_argument("--plan-attacks", type=int, default=11, help="... attacks (default 11)")
    ap.add_argument("--plan-mrms-trials", type=int, help="... embeddings per strength")
    ap.add_argument("--plan-strengths", type=int, help="... strengths (default: --strengths)")
    ap.add_argument("--no-plots", action="store_true")
    args = ap.parse_args(argv)

    shared = Path(args.shared)
    if not shared.is_dir():
        print(f"bench_tables: skipped, {shared} not found (the shared meshes are absent)")
        return 0
    paths = [shared / m for m in args.meshes.split(",") if m]
    missing = [str(p) for p in paths if not p.exists()]
    if missing:
        print(f"bench_tables: skipped, missing meshes: {', '.join(missing)}")
        return 0

    from jaxmark import Params
    from jaxmark.evaluate import EvalConfig, Settings, resolve_attacks, run_evaluation
    from jaxmark.evaluate.tables import timing_table

    out = Path(args.out) if args.out else ROOT / "benchmarks" / "results" / "tables" / args.label
    strengths = tuple(float(x) for x in args.strengths.split(","))
    attacks = resolve_attacks(args.attacks)
    table_c = {"strength": args.strength} if args.strength else {}
    settings = Settings(
        params=Params(
            analysis=args.analysis,
            lattice_floor=args.lattice_floor,
            lattice_ceiling=args.lattice_ceiling,
            high_band=not args.no_high_band,
            compensation=args.compensation,
            layout_forks=args.layout_forks,
            **table_c,
        ),
        wrong_keys=args.wrong_keys,
        h0_sequences=args.h0_sequences,
        mrms_samples=args.mrms_samples,
        seed=args.seed,
    )
    config = EvalConfig(
        meshes=tuple(str(p) for p in paths),
        attacks=attacks,
        trials=args.trials,
        out=out,
        settings=settings,
        strengths=strengths,
        mrms_trials=args.mrms_trials,
        workers=args.workers,
        scheduler=args.scheduler,
        plots=not args.no_plots,
    )
    info = machine()
    code = code_version()
    load0 = os.getloadavg()
    t0 = time.time()
    res = run_evaluation(config)
    wall = time.time() - t0
    load1 = os.getloadavg()
    timings = json.loads((out / "timings.json").read_text())
    cores = os.cpu_count() or 1
    mt = args.mrms_trials if args.mrms_trials is not None else args.trials
    plan = {
        "trials": args.plan_trials or args.trials,
        "attacks": args.plan_attacks,
        "wrong_keys": args.plan_wrong_keys if args.plan_wrong_keys is not None else args.wrong_keys,
        "h0_sequences": args.h0_sequences,
        "mrms_trials": args.plan_mrms_trials or args.plan_trials or mt,
        "strengths": args.plan_strengths or len(strengths),
    }
    info_path = out / "machine.json"
    old = json.loads(info_path.read_text()) if info_path.exists() else {}
    invocation = {
        "command": shlex.join([Path(sys.executable).name, *sys.argv]),
        "started": time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(t0)),
        "load_average_before": [round(x, 2) for x in load0],
        "load_average_after": [round(x, 2) for x in load1],
        "code": code,
        "backend": res.backend,
        "wall_s": round(wall, 1),
        "new_records": res.new_records,
        "failed_jobs": len(res.failures),
    }
    invocations = [*old.get("invocations", []), invocation]
    run_info = {
        "label": args.label,
        "note": args.note,
        "machine": info,
        "invocations": invocations,
        "per_cell": {
            "trials": args.trials,
            "wrong_keys_per_trial": args.wrong_keys,
            "h0_full_detections": args.trials * (args.wrong_keys + 1),
            "h0_batch_sequences_per_trial": args.h0_sequences,
            "h0_batch_detections": args.trials * args.h0_sequences,
            "embeddings_per_strength": mt,
        },
    }
    info_path.write_text(json.dumps(run_info, indent=1) + "\n")
    m = info
    work = [i for i in invocations if i["new_records"]]

    def code_text(c):
        if not c:
            return "code not recorded"
        extra = f" plus uncommitted edits in {', '.join(c['dirty'])}" if c["dirty"] else ""
        return f"code at {c['commit']}{extra}"

    runs = "; ".join(
        f"{i['started']}: {i['wall_s'] / 60:.1f} min, {i['new_records']} new records, "
        f"{i['failed_jobs']} failed jobs, backend {i['backend']}, load average "
        f"{i['load_average_before'][0]:.1f} -> {i['load_average_after'][0]:.1f}, "
        f"{code_text(i.get('code'))}"
        for i in work
    )
    readme = [
        f"# Tables I and II: {args.label}",
        "",
        *([f"**{args.note}**", ""] if args.note else []),
        f"Command: `{invocations[0]['command']}`",
        "",
        f"Machine: {m['cpu']}, {m['cores']} cores, {m['memory_gib']} GiB; {m['platform']}; "
        f"Python {m['python']}, JAX {m['jax']}, jaxmark {m['jaxmark']}. The machine is "
        f"shared: its load average is given with each invocation that did work.",
        "",
        f"Invocations that computed records: {runs or 'none'}.",
        "",
        f"Per cell: {args.trials} trials (keys), {args.wrong_keys} full wrong keys per trial "
        f"plus the unmarked mesh ({args.trials * (args.wrong_keys + 1)} H0 detections), "
        f"{args.h0_sequences} batch sequences per trial ({args.trials * args.h0_sequences} "
        f"H0 detections, the paper's protocol); Table II from {mt} embeddings per strength.",
        "",
        (out / "tables.md").read_text().replace("# Evaluation: Tables I and II", "## Tables", 1),
        "## Measured seconds (medians)",
        "",
        timing_table(timings),
        "",
        "## Estimated cost of a full run from these timings",
        "",
        *estimate(timings, plan, cores),
        "",
    ]
    (out / "README.md").write_text("\n".join(readme))
    print(f"bench_tables: {out / 'README.md'}")
    return 0 if not res.failures else 1


if __name__ == "__main__":
    sys.exit(main())
