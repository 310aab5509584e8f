"""The LIRIS benchmark's attacks: bit error rate of Cho et al.'s Methods I and II at 64 bits.

    .venv/bin/python benchmarks/bench_cho_liris.py                   # the full run
    .venv/bin/python benchmarks/bench_cho_liris.py --meshes fandisk.obj --trials 1 \\
        --attacks noise_0.1,simplification_50 --out /tmp/cl      # a smoke run

Cho, Prost and Jung (IEEE TSP 2007), Method I (bin mean) and Method II (bin variance),
``n_bits`` = 64 (``--bits``) at alpha 0.05 (``--alpha``, the ChoParams default), on the
four shared meshes (bunny, horse, igea, fandisk), under every attack of the LIRIS
benchmark (Wang, Lavoue, Denis, Baskurt, He, SMI 2010; ``jaxmark.attacks.LIRIS_ATTACKS``:
reordering, noise, similarity, Laplacian smoothing, quantization, subdivision,
simplification, cropping). :func:`jaxmark.evaluate.run_evaluation` with the methods
``cho-mean`` and ``cho-variance``: per mesh ``--trials`` keys (payloads), each attack
with its own seed; besides the BER it measures the zero-bit detection (bit
correlation, binomial Pfa) against ``--wrong-keys`` wrong keys, the unmarked mesh and
``--h0-sequences`` random payloads, so the EER comes with it. Resumable: the run
folder is ``OUT/run``.

Writes ``OUT/cho_liris.json`` (per method, mesh and attack: mean and max BER, EER of
both H0, trials; the MRMS of the embeddings) and ``OUT/cho_liris.md`` (one BER table
per method, attacks by meshes, and the MRMS).

Cost: Cho's embedding and extraction take well under a second even on the bunny, so the
run is the attacks themselves, each made twice per trial and method (on the marked and
the unmarked mesh). The 28 LIRIS attacks once on the bunny take 9 s (simplification
0.5-1.5 s each, the rest under 0.6 s), measured on the shared 2-core machine at load
average 7; by vertex count igea costs about 4 times the bunny, horse 1.4 times, fandisk
a fifth. The default run (5 trials, 2 methods, 4 meshes) is then about 5 x 2 x 2 x 9 s x
(1 + 4 + 1.4 + 0.2) = 1,200 s plus detections and MRMS, some 25 CPU minutes, 15 min
wall on the 2 cores. Meshes absent from ``--shared``: the script says so and exits 0.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from _report import write_report

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "meshes"
DEFAULT_OUT = ROOT / "benchmarks" / "results" / "cho_liris"
MESHES = "bunny.obj,horse.ply,igea.ply,fandisk.obj"
METHODS = ("cho-mean", "cho-variance")
NAMES = {"cho-mean": "Method I (bin mean)", "cho-variance": "Method II (bin variance)"}


def run_cho_liris(
    mesh_paths,
    out: Path,
    *,
    attacks="liris",
    trials=5,
    wrong_keys=10,
    h0_sequences=1000,
    bits=64,
    alpha=None,
    mrms_samples=100_000,
    workers=0,
    seed=0,
    progress=True,
    methods=METHODS,
) -> dict:
    """Run (or resume) the evaluation into ``out/run``, write the report; returns it."""
    from jaxmark import Params
    from jaxmark.evaluate import EvalConfig, Settings, resolve_attacks, run_evaluation

    t0 = time.perf_counter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    overrides = {"n_bits": bits}
    if alpha is not None:
        overrides["alpha"] = alpha
    config = EvalConfig(
        meshes=tuple(str(p) for p in mesh_paths),
        attacks=resolve_attacks(attacks),
        trials=trials,
        out=out / "run",
        settings=Settings(
            params=Params(),
            wrong_keys=wrong_keys,
            h0_sequences=h0_sequences,
            mrms_samples=mrms_samples,
            seed=seed,
        ),
        strengths=(),
        workers=workers,
        progress=progress,
        plots=False,
        methods=tuple(methods),
        baseline_params={m: dict(overrides) for m in methods},
    )
    res = run_evaluation(config)
    report = liris_report(res.summary, config)
    report.update(
        trials=trials,
        wrong_keys=wrong_keys,
        h0_sequences=h0_sequences,
        bits=bits,
        seed=seed,
        failed_jobs=len(res.failures),
        seconds=round(time.perf_counter() - t0, 1),
        meshes=[str(p) for p in mesh_paths],
    )
    write_outputs(out, report)
    return report


def liris_report(summary: dict, config) -> dict:
    """Per method: the parameters, the MRMS per mesh and per (mesh, attack) the figures."""
    from jaxmark.evaluate import resolve_baselines

    baselines = resolve_baselines(config)
    out = {"attacks": list(config.attacks), "methods": {}}
    for m in config.methods:
        msum = summary["methods"][m]
        p = baselines[m].params
        cells = []
        for c in msum["cells"]:
            cells.append(
                {
                    "mesh": c["mesh"],
                    "attack": c["attack"],
                    "trials": c["trials"],
                    "ber_mean": c["ber"]["mean"],
                    "ber_max": c["ber"]["max"],
                    "failed": c["ber"]["n_failed"],
                    "log10_eer": c["h0"]["full"]["log10_eer"],
                    "log10_eer_batch": c["h0"]["batch"]["log10_eer"],
                    "h1_correlation": c["h1"]["mean"],
                }
            )
        out["methods"][m] = {
            "n_bits": p.n_bits,
            "alpha": p.alpha,
            "centre": p.centre,
            "cells": cells,
            "embeddings": msum["embeddings"],
        }
    return out


def report_markdown(report: dict) -> str:
    """``cho_liris.md``: per method a BER table (attacks by meshes) and the MRMS."""
    from jaxmark.evaluate.tables import format_log10, format_value, mesh_order

    lines = [
        "# LIRIS benchmark attacks: Cho et al. 2007, Methods I and II",
        "",
        f"{report.get('trials')} trials (keys, payloads) per mesh, each attack with its own "
        f"seed; H0 per trial {report.get('wrong_keys')} wrong keys + the unmarked mesh and "
        f"{report.get('h0_sequences')} random payloads. Run seed {report.get('seed')}, "
        f"{report.get('seconds')} s, {report.get('failed_jobs')} failed jobs.",
        "",
    ]
    for m, d in report["methods"].items():
        meshes = mesh_order(list(dict.fromkeys(c["mesh"] for c in d["cells"])))
        index = {(c["mesh"], c["attack"]): c for c in d["cells"]}
        lines += [
            f"## {NAMES.get(m, m)}, {d['n_bits']} bits, alpha = {d['alpha']:g}: "
            "mean BER (max) [EER, H0 = wrong keys + unmarked]",
            "",
            "| attack | " + " | ".join(meshes) + " |",
            "|---|" + "---|" * len(meshes),
        ]
        for a in report["attacks"]:
            row = []
            for mesh in meshes:
                c = index.get((mesh, a))
                if c is None or not c["trials"] or c["ber_mean"] is None:
                    row.append("—")
                else:
                    row.append(
                        f"{c['ber_mean']:.3f} ({c['ber_max']:.3f}) [{format_log10(c['log10_eer'])}]"
                    )
            lines.append(f"| {a} | " + " | ".join(row) + " |")
        emb = {e["mesh"]: e for e in d["embeddings"]}
        lines += [
            "",
            "MRMS of the embeddings (median over the trials): "
            + ", ".join(
                f"{mesh} {format_value(emb[mesh]['median_mrms'], 3)}"
                for mesh in meshes
                if mesh in emb and emb[mesh]["n"]
            )
            + ".",
            "",
        ]
    lines += [
        "BER: share of the payload bits read wrong after the attack, mean (max) over the",
        "trials. EER: Gaussian fit of the bit correlation under H1 and H0, in log space.",
        "",
    ]
    return "\n".join(lines)


def write_outputs(out: Path, report: dict) -> list[Path]:
    """``out/cho_liris.json`` and ``out/cho_liris.md``."""
    return write_report(out, "cho_liris", report, report_markdown)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--shared", default=str(SHARED), help="folder of the reference meshes")
    ap.add_argument("--meshes", default=MESHES, help="file names in --shared, or paths")
    ap.add_argument("--attacks", default="liris", help="liris or LIRIS preset names")
    ap.add_argument("--trials", type=int, default=5)
    ap.add_argument("--wrong-keys", type=int, default=10)
    ap.add_argument("--h0-sequences", type=int, default=1000)
    ap.add_argument("--bits", type=int, default=64)
    ap.add_argument("--alpha", type=float, help="Cho strength alpha (default 0.05)")
    ap.add_argument("--mrms-samples", type=int, default=100_000)
    ap.add_argument("--workers", type=int, default=0, help="0: one per core; 1: inline")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=str(DEFAULT_OUT))
    ap.add_argument("--no-progress", action="store_true")
    args = ap.parse_args(argv)

    shared = Path(args.shared)
    paths = []
    for name in (m.strip() for m in args.meshes.split(",") if m.strip()):
        p = Path(name)
        paths.append(p if p.is_file() else shared / name)
    missing = [str(p) for p in paths if not p.is_file()]
    if missing or not paths:
        print(f"bench_cho_liris: skipped, missing meshes: {', '.join(missing) or 'none given'}")
        return 0
    report = run_cho_liris(
        paths,
        Path(args.out),
        attacks=args.attacks,
        trials=args.trials,
        wrong_keys=args.wrong_keys,
        h0_sequences=args.h0_sequences,
        bits=args.bits,
        alpha=args.alpha,
        mrms_samples=args.mrms_samples,
        workers=args.workers,
        seed=args.seed,
        progress=not args.no_progress,
    )
    print(report_markdown(report))
    print(f"bench_cho_liris: wrote {args.out}/cho_liris.json and cho_liris.md")
    return 0


if __name__ == "__main__":
    sys.exit(main())
