"""The ``jaxmark`` command line.

    jaxmark embed IN OUT --key KEY [--strength C] [--patches K] [--n-low NL] [--n-high NH]
        [--analysis smoothed|surface] [--lattice-floor U0] [--lattice-ceiling U1]
        [--no-high-band] [--compensation ALPHA]
    jaxmark detect IN --key KEY [--json] [--timings] [--layout-forks F]
    jaxmark detect IN [IN ...] | DIR --key KEY   (one JSON line a suspect)
    jaxmark attack IN OUT NAME [--param name=value ...] --seed S
    jaxmark evaluate --meshes ... --attacks paper|liris|table3|NAME,... --trials N --wrong-keys M
                     --out DIR [--method spheroidal,cho-mean,cho-variance] [--cho-bits B]
                     [--cho-alpha A]
    jaxmark tune IN OUT.json --key KEY [--attacks ...]
    jaxmark demo

The key may also come from ``--key-file PATH`` or the ``JAXMARK_KEY``
environment variable, so that it need not show in a process list. Errors are
one line on stderr and exit status 2. ``--timings`` (embed, detect, demo) prints
where a command's time went as one JSON line on stderr (:mod:`jaxmark._timings`).
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import sys
import time
from pathlib import Path

from jaxmark.cli_options import CLIError
from jaxmark.cli_options import key_from as _key
from jaxmark.cli_options import params_from as _params
from jaxmark.cli_research import cmd_evaluate as _cmd_evaluate
from jaxmark.cli_research import cmd_tune as _cmd_tune


def _timer(args):
    """The command's phase timer: ``--timings`` prints where the time went (stderr)."""
    if getattr(args, "timings", False):
        from jaxmark._timings import Timings

        return Timings().activate()
    from jaxmark._timings import NoTimings

    return NoTimings()


def _cmd_embed(args):
    tm = args.timer
    with tm.phase("import"):
        from jaxmark.mesh.io import load_mesh, save_mesh
        from jaxmark.scheme.watermark import embed

    out = Path(args.output)
    if out.exists() and not args.overwrite:
        raise CLIError(f"{out} exists; pass --overwrite to replace it")
    if Path(args.input).resolve() == out.resolve() and not args.overwrite:
        raise CLIError("output would overwrite the input; pass --overwrite to allow it")
    params = _params(args)
    key = _key(args)
    with tm.phase("load"):
        mesh = load_mesh(args.input)
    t0 = time.perf_counter()
    say = (lambda s: print(s, file=sys.stderr)) if args.verbose else None
    with tm.phase("work"):
        marked, trace = embed(mesh, key, params, callback=say, return_trace=True)
    dt = time.perf_counter() - t0
    with tm.phase("save"):
        save_mesh(marked, out, overwrite=args.overwrite)
    placed = trace.n_patches[-1]
    short = f" ({placed} of {params.n_patches} patches placed)" if placed < params.n_patches else ""
    print(
        f"embedded into {out}: D_L={trace.d_low[-1]:.5f} D_H={trace.d_high[-1]:.5f} "
        f"after {len(trace.d_low) - 1} iterations, {dt:.1f} s{short}"
    )


def _cmd_detect(args):
    tm = args.timer
    params = _params(args)
    key = _key(args)
    if len(args.input) > 1 or Path(args.input[0]).is_dir():
        with tm.phase("work"):
            return _detect_batch(args.input, key, params)
    with tm.phase("import"):
        from jaxmark.mesh.io import load_mesh
        from jaxmark.scheme.watermark import detect
    with tm.phase("load"):
        mesh = load_mesh(args.input[0])
    with tm.phase("work"):
        det = detect(mesh, key, params)
    with tm.phase("output"):
        _print_detection(det, params, args.json)


def _print_detection(det, params, as_json: bool) -> None:
    if as_json:
        print(json.dumps(det.as_dict()))
    else:
        verdict = "WATERMARKED" if det.watermarked else "not watermarked"
        print(
            f"{verdict}: D_L={det.d_low:.5f} (Pfa 10^{det.log10_pfa_low:.1f}, threshold "
            f"{det.threshold_low:.4f} for Pfa {params.pfa:g}), D_H={det.d_high:.5f} "
            f"(Pfa 10^{det.log10_pfa_high:.1f}); {det.n_low}+{det.n_high} coefficients, "
            f"{det.n_patches} patches"
        )


def _detect_batch(paths, key, params):
    """Several suspects (or a folder): one JSON line each on stdout, as it is done."""
    from jaxmark.batch import detect_many

    failed = total = 0
    for row in detect_many(paths, key, params):
        total += 1
        failed += "error" in row
        print(json.dumps(row), flush=True)
    if failed:
        raise CLIError(f"{failed} of {total} suspects could not be analysed (see their JSON lines)")


def _parse_value(text: str):
    for conv in (int, float):
        try:
            return conv(text)
        except ValueError:
            pass
    if text.lower() in ("true", "false"):
        return text.lower() == "true"
    return text


def _cmd_attack(args):
    from jaxmark import load_mesh, save_mesh
    from jaxmark.attacks import find_attack

    try:
        fn, params = find_attack(args.name)
    except ValueError as exc:
        raise CLIError(str(exc)) from None
    for item in args.param or []:
        if "=" not in item:
            raise CLIError(f"--param takes name=value, got {item!r}")
        k, v = item.split("=", 1)
        params[k] = _parse_value(v)
    out = Path(args.output)
    if out.exists() and not args.overwrite:
        raise CLIError(f"{out} exists; pass --overwrite to replace it")
    mesh = load_mesh(args.input)
    from jaxmark.mesh.io import Mesh

    try:
        v, f = fn(mesh.vertices, mesh.faces, **params, seed=args.seed)
    except TypeError as exc:
        raise CLIError(f"attack {args.name}: {exc}") from exc
    same = len(v) == mesh.n_vertices and f.shape == mesh.faces.shape and (f == mesh.faces).all()
    result = mesh.with_vertices(v) if same else Mesh(vertices=v, faces=f)
    save_mesh(result, out, overwrite=args.overwrite)
    print(f"{args.name} -> {out}: {len(v)} vertices, {len(f)} faces")


def _cmd_demo(args):
    tm = args.timer
    with tm.phase("import"):
        import numpy as np

        from jaxmark import Mesh, Params, bumpy_blob, detect, embed
        from jaxmark.attacks import random_similarity, uniform_noise

    with tm.phase("work"):
        print("jaxmark demo: a procedural bumpy blob (10,242 vertices), key 'demo-key'")
        v, f = bumpy_blob(subdivisions=5)
        mesh = Mesh(vertices=v, faces=f)
        params = Params()
        t0 = time.perf_counter()
        marked, trace = embed(mesh, "demo-key", params, return_trace=True)
        print(
            f"embed: {len(trace.d_low) - 1} closed-loop iterations, "
            f"{time.perf_counter() - t0:.1f} s; "
            f"vertex RMS change {np.sqrt(((marked.vertices - v) ** 2).sum(1).mean()):.2e} "
            f"(bounding-box diagonal {np.linalg.norm(v.max(0) - v.min(0)):.2f})"
        )
        va, fa = uniform_noise(
            np.asarray(marked.vertices), np.asarray(marked.faces), percent=0.1, seed=1
        )
        va, fa = random_similarity(va, fa, seed=2)
        attacked = Mesh(vertices=va, faces=fa)
        rows = [
            ("marked, right key", marked, "demo-key"),
            ("marked + 0.1% noise + similarity, right key", attacked, "demo-key"),
            ("marked + 0.1% noise + similarity, wrong key", attacked, "not-the-key"),
            ("original, right key", mesh, "demo-key"),
        ]
        for label, m, k in rows:
            d = detect(m, k, params)
            print(
                f"  {label:46s} D_L={d.d_low:.4f} Pfa=10^{d.log10_pfa_low:7.1f} "
                f"-> {'WATERMARKED' if d.watermarked else 'not watermarked'}"
            )


DETECT_HELP = """\
Test suspects for a key's watermark.

With one file, print the verdict (with --json: the Detection as JSON).

With several files or folders (a folder: its mesh files, sorted by name, not
recursive), screen them all in one process, sharing the compiled kernels and
the key's derivation, and print one JSON line per suspect as it is done:
  {"path": ..., <the Detection fields, as --json prints them>}
  {"path": ..., "error": "<one line>"}   (a file that cannot be loaded or
                                           analysed: reported, then skipped)
Exit status 0 when every suspect was analysed, watermarked or not; 2 when any
errored. Example:
  jaxmark detect suspects/ extra.ply --key-file key.txt > verdicts.jsonl
"""


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="jaxmark", description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="command", required=True)

    def key_args(p):
        p.add_argument("--key", help="the private key (prefer --key-file or JAXMARK_KEY)")
        p.add_argument("--key-file", help="read the key from this file")

    def timings_arg(p):
        p.add_argument(
            "--timings", action="store_true",
            help="print on stderr where the time went (start and imports, load, work, "
            "JAX's tracing and compilation, save), as one JSON line",
        )  # fmt: skip

    def scheme_args(p):
        p.add_argument("--strength", type=float, help="embedding strength c (default 0.01)")
        p.add_argument("--patches", type=int, help="number of patches K (default 7)")
        p.add_argument("--n-low", type=int, help="N_L (default 5)")
        p.add_argument("--n-high", type=int, help="N_H (default 12)")
        p.add_argument(
            "--analysis", choices=("smoothed", "surface"),
            help="smoothed (default: the paper's, tied to the connectivity) or surface "
            "(a function of the surface: survives remeshing; weaker under noise)",
        )  # fmt: skip
        p.add_argument(
            "--lattice-floor", type=float,
            help="u0: below it the low band's lattice cells stop shrinking (about 2c u0 "
            "wide; default 0: the paper's relative lattice; e.g. 0.02 keeps the small "
            "coefficients' votes under noise on fine meshes)",
        )  # fmt: skip
        p.add_argument(
            "--lattice-ceiling", type=float, metavar="U1",
            help="U1: above it the low band's lattice cells stop growing (about 2c U1 "
            "wide) and D_L's weights stop at U1 (default 0: the paper's relative "
            "lattice); the distortion the patches of large relief cost is cut",
        )  # fmt: skip
        p.add_argument(
            "--layout-forks", type=int, metavar="F",
            help="detection also tries the F layout decisions nearest their thresholds "
            "the other way, one at a time, and reports the best layout with its Pfa "
            "times the layouts tried (surface analysis; default 0: one layout)",
        )  # fmt: skip
        p.add_argument(
            "--no-high-band", action="store_true",
            help="embed the low band only (the one detection decides on): D_H is then at "
            "chance, and the distortion the high band cost is saved",
        )  # fmt: skip
        p.add_argument(
            "--compensation", type=float, metavar="ALPHA",
            help="distortion compensation: move each low-band coefficient only this "
            "fraction (0, 1] of the way to its lattice point (default 1: the paper's "
            "rule); with a c about 1/ALPHA larger, the same distortion buys more margin",
        )  # fmt: skip
        p.add_argument("--tuned", help="per-degree strengths from `jaxmark tune` (a JSON file)")

    p = sub.add_parser("embed", help="watermark a mesh")
    p.add_argument("input")
    p.add_argument("output")
    key_args(p)
    scheme_args(p)
    p.add_argument("--overwrite", action="store_true", help="allow replacing OUT")
    p.add_argument("-v", "--verbose", action="store_true", help="print each iteration")
    timings_arg(p)
    p.set_defaults(func=_cmd_embed)

    p = sub.add_parser(
        "detect",
        help="test a mesh (or many) for a key's watermark",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description=DETECT_HELP,
    )
    p.add_argument(
        "input",
        nargs="+",
        metavar="SUSPECT",
        help="a mesh file (.obj .ply .off .stl .glb) or a folder",
    )
    key_args(p)
    scheme_args(p)
    p.add_argument(
        "--json", action="store_true", help="print the Detection as JSON (always, for many)"
    )
    timings_arg(p)
    p.set_defaults(func=_cmd_detect)

    p = sub.add_parser("attack", help="apply a named attack (a preset or a function)")
    p.add_argument("input")
    p.add_argument("output")
    p.add_argument("name")
    p.add_argument("--param", action="append", help="name=value, repeatable")
    p.add_argument("--seed", type=int, required=True)
    p.add_argument("--overwrite", action="store_true")
    p.set_defaults(func=_cmd_attack)

    p = sub.add_parser("evaluate", help="Tables I and II: EER under attacks, MRMS")
    p.add_argument("--meshes", required=True, help="mesh files, comma-separated")
    p.add_argument(
        "--attacks",
        default="paper",
        help="paper, liris, table3, letters A-K or preset names, comma-separated",
    )
    p.add_argument(
        "--method",
        default="spheroidal",
        help="methods measured, comma-separated: spheroidal (jaxmark's scheme), cho-mean, "
        "cho-variance (Cho et al. 2007, Methods I and II); default spheroidal",
    )
    p.add_argument("--cho-bits", type=int, help="payload bits of the Cho methods (default 64)")
    p.add_argument("--cho-alpha", type=float, help="strength alpha of the Cho methods (0.05)")
    p.add_argument("--trials", type=int, default=10, help="keys per mesh (H1 trials a cell)")
    p.add_argument("--wrong-keys", type=int, default=20, help="full wrong keys per trial")
    p.add_argument(
        "--h0-sequences",
        type=int,
        default=1000,
        help="random watermark sequences per trial (the paper's H0 protocol)",
    )
    p.add_argument("--out", required=True, help="output folder (resumed if it exists)")
    p.add_argument(
        "--workers", type=int, default=0, help="local processes (default: one per core; 1: inline)"
    )
    p.add_argument("--scheduler", help="Dask scheduler address: run on that cluster")
    p.add_argument("--strengths", default="0.003,0.006,0.01", help="c_nm of Table II")
    p.add_argument("--mrms-trials", type=int, help="embeddings per strength (default --trials)")
    p.add_argument("--mrms-samples", type=int, default=100_000, help="MRMS samples a side")
    p.add_argument("--seed", type=int, default=0, help="run seed (keys, attacks, H0)")
    p.add_argument("--no-plots", action="store_true", help="do not write the PNG figures")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    scheme_args(p)
    p.set_defaults(func=_cmd_evaluate)

    p = sub.add_parser("tune", help="tune per-degree strengths against attacks (optax)")
    p.add_argument("input")
    p.add_argument("output", help="JSON file for the tuned strengths")
    key_args(p)
    scheme_args(p)
    p.add_argument(
        "--attacks",
        default="B_noise_0.3,E_taubin_2",
        help="differentiable attacks, comma-separated (paper A-G, noise_X, taubin_N)",
    )
    p.add_argument("--steps", type=int, default=60, help="optimizer steps")
    p.add_argument("--lr", type=float, default=0.1, help="Adam learning rate on log c")
    p.add_argument("--budget", type=float, help="MRMS proxy budget (default: that of --strength)")
    p.add_argument("--worst", type=float, default=0.0, help="weight of the worst case (0..1)")
    p.add_argument("--granularity", choices=("degree", "band"), default="degree")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--overwrite", action="store_true", help="allow replacing OUT")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_tune)

    p = sub.add_parser("demo", help="embed, attack and detect on a procedural mesh")
    timings_arg(p)
    p.set_defaults(func=_cmd_demo)
    return ap


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    args.timer = _timer(args)
    try:
        args.func(args)
    except CLIError as exc:
        print(f"jaxmark: {exc}", file=sys.stderr)
        return 2
    except (ValueError, TypeError, OSError, FileExistsError) as exc:
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        print(f"jaxmark: {msg}", file=sys.stderr)
        return 2
    finally:
        sys.stdout.flush()
        args.timer.print()
    return 0


def run() -> None:
    """The command line as a process (the ``jaxmark`` script, ``python -m jaxmark``):
    :func:`main`, then the process ends without the interpreter's teardown, once
    logging, stdout and stderr are flushed. Everything a command writes is closed and
    renamed into place, and every compiled kernel is in the persistent cache, before
    :func:`main` returns; the teardown (JAX's backends, XLA's thread pools, the
    arrays' destructors) took 0.4-0.5 s of a 5 s ``jaxmark detect`` on the bunny
    (``benchmarks/results/cold_start.md``). An exception out of :func:`main` still
    ends the process the ordinary way, with its traceback."""
    code = main()
    logging.shutdown()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe: nothing more can reach it
            pass
    os._exit(code)


if __name__ == "__main__":
    run()
