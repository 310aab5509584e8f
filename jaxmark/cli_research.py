"""The research commands of ``jaxmark``: ``evaluate`` (the paper's tables with the
harness of :mod:`jaxmark.evaluate`) and ``tune`` (strengths by gradient descent,
:mod:`jaxmark.tune`). Their heavy imports happen only when they run."""

from __future__ import annotations

import sys
import time
from pathlib import Path

from jaxmark.cli_options import CLIError
from jaxmark.cli_options import key_from as _key
from jaxmark.cli_options import params_from as _params


def cmd_evaluate(args):
    """``jaxmark evaluate``: the harness over meshes x attacks x trials, resumable."""
    from jaxmark.attacks import resolve_presets
    from jaxmark.evaluate import EvalConfig, EvalError, Settings, run_evaluation
    from jaxmark.evaluate.trials import check_methods

    def floats(text, what):
        try:
            vals = tuple(float(x) for x in text.split(",") if x.strip())
        except ValueError:
            raise CLIError(f"{what} takes numbers separated by commas, got {text!r}") from None
        if not vals:
            raise CLIError(f"{what} is empty")
        return vals

    meshes = tuple(m for m in args.meshes.split(",") if m.strip())
    if not meshes:
        raise CLIError("--meshes is empty")
    for m in meshes:
        if not Path(m).is_file():
            raise CLIError(f"mesh file {m} not found")
    for name in ("trials", "wrong_keys", "h0_sequences", "mrms_samples"):
        if getattr(args, name) is not None and getattr(args, name) < (1 if name == "trials" else 0):
            raise CLIError(f"--{name.replace('_', '-')} must be >= {1 if name == 'trials' else 0}")
    try:
        methods = check_methods(args.method.split(","))
        attacks = resolve_presets(args.attacks)
    except ValueError as exc:
        raise CLIError(str(exc)) from None
    cho = {}
    if args.cho_bits is not None:
        cho["n_bits"] = args.cho_bits
    if args.cho_alpha is not None:
        cho["alpha"] = args.cho_alpha
    if cho and all(m == "spheroidal" for m in methods):
        raise CLIError("--cho-bits and --cho-alpha need --method cho-mean or cho-variance")
    baseline_params = {m: dict(cho) for m in methods if m.startswith("cho-") and cho}
    settings = Settings(
        params=_params(args),
        wrong_keys=args.wrong_keys,
        h0_sequences=args.h0_sequences,
        mrms_samples=args.mrms_samples,
        seed=args.seed,
    )
    config = EvalConfig(
        meshes=meshes,
        attacks=attacks,
        trials=args.trials,
        out=Path(args.out),
        settings=settings,
        strengths=floats(args.strengths, "--strengths"),
        mrms_trials=args.mrms_trials,
        workers=args.workers,
        scheduler=args.scheduler,
        progress=not args.no_progress,
        plots=not args.no_plots,
        methods=methods,
        baseline_params=baseline_params,
    )
    try:
        res = run_evaluation(config)
    except EvalError as exc:
        raise CLIError(str(exc)) from None
    except KeyboardInterrupt:
        print(
            f"jaxmark evaluate: interrupted; what finished is in {args.out}/records.jsonl: "
            "run the same command again to resume",
            file=sys.stderr,
        )
        raise SystemExit(130) from None
    print(f"{res.new_records} new records, {res.seconds:.0f} s; tables in {args.out}/tables.md")
    if res.failures:
        raise CLIError(
            f"{len(res.failures)} jobs failed (see {args.out}/errors.jsonl); "
            "run again to retry them"
        )


def cmd_tune(args):
    """``jaxmark tune``: per-degree strengths against attacks, saved as JSON."""
    from jaxmark import load_mesh
    from jaxmark.tune import tune

    out = Path(args.output)
    if out.exists() and not args.overwrite:
        raise CLIError(f"{out} exists; pass --overwrite to replace it")
    if args.steps < 1:
        raise CLIError("--steps must be >= 1")
    attacks = tuple(a.strip() for a in args.attacks.split(",") if a.strip())
    if not attacks:
        raise CLIError("--attacks is empty")
    params = _params(args)
    key = _key(args)
    mesh = load_mesh(args.input)
    t0 = time.perf_counter()
    try:
        tuned = tune(
            mesh, key, params, attacks=attacks, steps=args.steps, learning_rate=args.lr,
            budget=args.budget, worst=args.worst, granularity=args.granularity,
            seed=args.seed, progress_bar=not args.no_progress,
        )  # fmt: skip
    except KeyError as exc:
        raise CLIError(str(exc).strip("'\"")) from exc
    tuned.save(out)
    c = ", ".join(f"{v:.4f}" for v in tuned.strengths_by_degree[1 : params.n_low + 1])
    start, final = tuned.info["start_margins"], tuned.info["final_margins"]
    print(
        f"tuned c_1..c_{params.n_low} = {c} in {time.perf_counter() - t0:.0f} s "
        f"(MRMS proxy {tuned.expected_proxy:.3e}); margins "
        + ", ".join(
            f"{a} {s:+.3f} -> {f:+.3f}" for a, s, f in zip(attacks, start, final, strict=True)
        )
        + f"; saved to {out}"
    )
