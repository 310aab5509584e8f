"""The paper's Table III on the bunny: Cho et al.'s Methods I and II and jaxmark at equal MRMS.

    .venv/bin/python benchmarks/bench_table3.py                       # the full run
    .venv/bin/python benchmarks/bench_table3.py --trials 1 --wrong-keys 2 \\
        --attacks table3_noise_0.1,table3_simplification_0.3 --out /tmp/t3   # a smoke run

Konstantinides et al. (IEEE TMM 2009), Table III: the EER of Cho, Prost and Jung's
(IEEE TSP 2007) Method I (bin mean) and Method II (bin variance) and of the paper's
scheme on the bunny, after quadric simplification removing 30, 50, 70 % of the
vertices and noise of 0.1, 0.2, 0.3 %, every method at MRMS 0.41e-4 (the Cho figures
are copied from Cho's paper; here every figure is measured, in the same harness).

1. Strengths. For each method the strength whose embedding gives the target MRMS, by
   bisection (:func:`jaxmark.baselines.find_strength`; Cho: alpha, through
   ``BaselineMethod.strength_for_mrms``; jaxmark: ``Params.strength`` c, bracketed
   around the linear estimate from one probe embedding, MRMS being close to linear in
   c), with one fixed key. Where a Cho method's MRMS floor lies above the target (bins
   whose own statistic is on the wrong side must move whatever alpha is), the smallest
   alpha tried is used and the table says so. The search is stored in
   ``strengths.json`` and reused by a later run with the same mesh and target.
2. Trials. :func:`jaxmark.evaluate.run_evaluation` with the three methods at those
   strengths, the Table III attacks (``table3`` presets of
   :mod:`jaxmark.evaluate.trials`, no similarity after them), ``--trials`` keys, each
   attack with its own seed; H0 = ``--wrong-keys`` wrong keys and the unmarked mesh,
   and ``--h0-sequences`` random sequences (payloads for Cho) against the right key.
   Resumable: the run folder is ``OUT/run``.
3. Output (``table3_report.py``). ``OUT/table3.json`` and ``OUT/table3.md``: per attack
   and method the Gaussian-fit EER (both H0), the mean BER for Cho, the paper's figure
   beside ours, and the MRMS reached (search, and the median over the trials' embeddings).

Cost, measured on the shared 2-core machine at load average 5-8 (a 1-trial, 2-attack,
2-wrong-key check on the bunny): the jaxmark embedding of the bunny takes 52 s, one
attack trial 29 s with 2 wrong keys plus 2.1 s per further wrong key (67 s with 20);
Cho's embedding, extraction and attack trial stay under a second, its alpha search
(2-10 embeddings) a few seconds. The default run (10 trials, 6 attacks, 20 wrong keys,
1000 sequences) is about 10 x 53 + 60 x 67 = 4,550 s of CPU for jaxmark, plus its
strength search (a probe and at most 8 embeddings, about 8 min) and 2 min for Cho:
about 1.4 CPU hours, some 45-50 min wall on the 2 cores (``--workers 2``, the default).
Cho's Method I at 64 bits cannot reach MRMS 0.41e-4 on the bunny with the search key
(its MRMS floor there is 7.4e-5): it runs at its smallest alpha, which the table says.

``--mesh`` takes another mesh file (for tests); without it the shared bunny is used, and
when that file is absent the script says so and exits 0.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from pathlib import Path

from table3_report import report_markdown, table3_report, write_outputs

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "meshes"
DEFAULT_OUT = ROOT / "benchmarks" / "results" / "table3"
METHODS = ("cho-mean", "cho-variance", "spheroidal")
TARGET_MRMS = 0.41e-4
STRENGTH_KEY = "jaxmark bench_table3 strength search"


def _search_dict(search, seconds: float, **extra) -> dict:
    return {
        "strength": search.strength,
        "mrms": search.mrms,
        "target": search.target,
        "converged": search.converged,
        "evaluations": search.evaluations,
        "history": [list(h) for h in search.history],
        "seconds": round(seconds, 2),
        **extra,
    }


def spheroidal_strength(
    mesh, target: float, params, *, n_samples: int, rtol: float = 0.03, max_iter: int = 8
):
    """``Params.strength`` c giving MRMS ``target``: one probe embedding at c = 0.003, then
    :func:`jaxmark.baselines.find_strength` on [c*/1.25, 1.25 c*] around the linear
    estimate c* (a wider bracket when that one fails), at most ``max_iter`` embeddings.

    The scheme's MRMS is not exactly monotone in c (its closed-loop embedding stops
    after a varying number of iterations: on a 2,562-vertex blob, +-25 % between
    neighbouring c), so the search may end without meeting ``rtol``; it then returns
    the closest c tried (``converged`` False). Returns a dict (strength, mrms,
    converged, evaluations, history, seconds, key_attempt, probe)."""
    import jaxmark
    from jaxmark.baselines import find_strength
    from jaxmark.metrics import mrms

    t0 = time.perf_counter()
    attempt = 0
    while True:  # a key whose patches fit (the evaluation's own keys do the same)
        key = f"{STRENGTH_KEY}/{attempt}"
        try:
            probe = jaxmark.embed(mesh, key, params.replace(strength=0.003))
            break
        except jaxmark.PatchError:
            attempt += 1
            if attempt >= 8:
                raise
    m0 = mrms(mesh.vertices, mesh.faces, probe.vertices, probe.faces, n_samples=n_samples, seed=0)

    def embed_at(c: float):
        return jaxmark.embed(mesh, key, params.replace(strength=float(c)))

    guess = min(0.5, 0.003 * target / m0) if m0 > 0 else 0.003
    try:
        search = find_strength(
            mesh,
            target,
            embed_at,
            lo=guess / 1.25,
            hi=guess * 1.25,
            hi_limit=0.9,
            rtol=rtol,
            n_samples=n_samples,
            max_iter=max_iter,
        )
    except ValueError:
        search = find_strength(
            mesh,
            target,
            embed_at,
            lo=1e-4,
            hi=0.01,
            hi_limit=0.9,
            rtol=rtol,
            n_samples=n_samples,
            on_unreachable="closest",
            max_iter=max(max_iter, 12),
        )
    return _search_dict(search, time.perf_counter() - t0, key_attempt=attempt, probe=[0.003, m0])


def cho_strength(mesh, target: float, method: str, *, bits: int, n_samples: int):
    """Cho's alpha giving MRMS ``target`` (``on_unreachable="closest"``: below the
    method's floor, the smallest alpha tried, ``converged`` False)."""
    from jaxmark.baselines import ChoWarning, cho_key, get_method

    t0 = time.perf_counter()
    m = get_method(method, n_bits=bits)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ChoWarning)
        search = m.strength_for_mrms(
            mesh,
            cho_key(STRENGTH_KEY),
            target,
            on_unreachable="closest",
            return_search=True,
            n_samples=n_samples,
        )
    return _search_dict(search, time.perf_counter() - t0)


def find_strengths(
    mesh,
    mesh_sha: str,
    methods,
    *,
    target: float,
    bits: int,
    n_samples: int,
    params,
    given: dict,
    cache_file: Path | None,
) -> dict:
    """Per method the search dict (``given``: method -> strength, no search). A search
    stored in ``cache_file`` for the same mesh, target, bits and samples is reused."""
    cache = {}
    if cache_file is not None and cache_file.exists():
        cache = json.loads(cache_file.read_text())
    out = {}
    for m in methods:
        tag = json.dumps(
            {
                "mesh": mesh_sha,
                "target": target,
                "bits": bits if m != "spheroidal" else None,
                "samples": n_samples,
                "method": m,
            },
            sort_keys=True,
        )
        if given.get(m) is not None:
            out[m] = {"strength": float(given[m]), "given": True}
            continue
        if tag in cache:
            out[m] = cache[tag]
            continue
        print(f"bench_table3: searching the strength of {m} for MRMS {target:g} ...", flush=True)
        if m == "spheroidal":
            out[m] = spheroidal_strength(mesh, target, params, n_samples=n_samples)
        else:
            out[m] = cho_strength(mesh, target, m, bits=bits, n_samples=n_samples)
        print(
            f"bench_table3: {m}: strength {out[m]['strength']:.5g}, MRMS {out[m]['mrms']:.4g} "
            f"({out[m]['evaluations']} embeddings, {out[m]['seconds']:.0f} s)",
            flush=True,
        )
        cache[tag] = out[m]
        if cache_file is not None:
            cache_file.parent.mkdir(parents=True, exist_ok=True)
            cache_file.write_text(json.dumps(cache, indent=1) + "\n")
    return out


def run_table3(
    mesh_path: Path,
    out: Path,
    *,
    methods=METHODS,
    attacks="table3",
    trials=10,
    wrong_keys=20,
    h0_sequences=1000,
    target=TARGET_MRMS,
    bits=64,
    mrms_samples=100_000,
    given=None,
    workers=0,
    seed=0,
    progress=True,
    params=None,
) -> dict:
    """Steps 1-3 of the module docstring; returns the report (as in ``table3.json``).

    ``params``: the scheme's Params (default ``Params()``, the paper's K = 7, N_L = 5,
    N_H = 12); its strength is replaced by the one found."""
    from jaxmark import Params
    from jaxmark.evaluate import EvalConfig, Settings, resolve_attacks, run_evaluation
    from jaxmark.evaluate.files import file_sha256
    from jaxmark.mesh.loaders import load_mesh

    t_start = time.perf_counter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    mesh = load_mesh(mesh_path)
    sha = file_sha256(Path(mesh_path))  # as the harness keys its runs
    params = Params() if params is None else params
    strengths = find_strengths(
        mesh,
        sha,
        methods,
        target=target,
        bits=bits,
        n_samples=mrms_samples,
        params=params,
        given=given or {},
        cache_file=out / "strengths.json",
    )
    c = strengths["spheroidal"]["strength"] if "spheroidal" in strengths else params.strength
    config = EvalConfig(
        meshes=(str(mesh_path),),
        attacks=resolve_attacks(attacks),
        trials=trials,
        out=out / "run",
        settings=Settings(
            params=params.replace(strength=c),
            wrong_keys=wrong_keys,
            h0_sequences=h0_sequences,
            mrms_samples=mrms_samples,
            seed=seed,
        ),
        strengths=(c,),
        mrms_trials=trials,
        workers=workers,
        progress=progress,
        plots=False,
        methods=tuple(methods),
        baseline_params={
            m: {"alpha": strengths[m]["strength"], "n_bits": bits}
            for m in methods
            if m != "spheroidal"
        },
    )
    res = run_evaluation(config)
    report = table3_report(res.summary, config, strengths, target)
    report.update(
        mesh=str(mesh_path),
        mesh_sha256=sha,
        n_vertices=int(mesh.n_vertices),
        trials=trials,
        wrong_keys=wrong_keys,
        h0_sequences=h0_sequences,
        bits=bits,
        seed=seed,
        failed_jobs=len(res.failures),
        seconds=round(time.perf_counter() - t_start, 1),
    )
    write_outputs(out, report)
    return report


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--mesh", help="mesh file (default: the shared bunny)")
    ap.add_argument("--shared", default=str(SHARED), help="folder of the reference meshes")
    ap.add_argument("--methods", default=",".join(METHODS))
    ap.add_argument("--attacks", default="table3", help="table3 or preset names, comma-separated")
    ap.add_argument("--trials", type=int, default=10)
    ap.add_argument("--wrong-keys", type=int, default=20)
    ap.add_argument("--h0-sequences", type=int, default=1000)
    ap.add_argument("--target-mrms", type=float, default=TARGET_MRMS)
    ap.add_argument("--bits", type=int, default=64, help="Cho payload bits")
    ap.add_argument("--mrms-samples", type=int, default=100_000)
    ap.add_argument("--strength-spheroidal", type=float, help="skip jaxmark's strength search")
    ap.add_argument("--analysis", default="smoothed", choices=("smoothed", "surface"))
    ap.add_argument("--lattice-floor", type=float, default=0.0, help="Params.lattice_floor u0")
    ap.add_argument("--no-high-band", action="store_true", help="Params(high_band=False)")
    ap.add_argument("--compensation", type=float, default=1.0, help="Params.compensation alpha")
    ap.add_argument("--alpha-mean", type=float, help="skip Cho I's alpha search")
    ap.add_argument("--alpha-variance", type=float, help="skip Cho II's alpha search")
    ap.add_argument("--workers", type=int, default=0, help="0: one per core; 1: inline")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=str(DEFAULT_OUT))
    ap.add_argument("--no-progress", action="store_true")
    args = ap.parse_args(argv)

    mesh = Path(args.mesh) if args.mesh else Path(args.shared) / "bunny.obj"
    if not mesh.is_file():
        print(f"bench_table3: skipped, {mesh} not found (the shared meshes are absent)")
        return 0
    from jaxmark import Params

    methods = tuple(m.strip() for m in args.methods.split(",") if m.strip())
    bad = [m for m in methods if m not in METHODS]
    if bad or not methods:
        print(f"bench_table3: unknown method {bad[0] if bad else ''!r}; use {METHODS}")
        return 2
    report = run_table3(
        mesh,
        Path(args.out),
        methods=methods,
        attacks=args.attacks,
        trials=args.trials,
        wrong_keys=args.wrong_keys,
        h0_sequences=args.h0_sequences,
        target=args.target_mrms,
        bits=args.bits,
        mrms_samples=args.mrms_samples,
        workers=args.workers,
        seed=args.seed,
        progress=not args.no_progress,
        params=Params(
            analysis=args.analysis,
            lattice_floor=args.lattice_floor,
            high_band=not args.no_high_band,
            compensation=args.compensation,
        ),
        given={
            "spheroidal": args.strength_spheroidal,
            "cho-mean": args.alpha_mean,
            "cho-variance": args.alpha_variance,
        },
    )
    print(report_markdown(report))
    print(f"bench_table3: wrote {args.out}/table3.json and table3.md")
    return 0


if __name__ == "__main__":
    sys.exit(main())
