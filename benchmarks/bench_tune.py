"""Benchmark: the strength tuner and the adversarial attacks on the shared meshes.

For each mesh (bunny, fandisk from ../shared/meshes; skipped when absent), with
the paper's parameters (K = 7, N_L = 5, N_H = 12, c = 0.01):

1. **Tune** per-degree strengths c_1..c_5 (:func:`jaxmark.tune.tune`) on one
   training key under differentiable noise and Taubin attacks (each followed by a
   random similarity), at the expected MRMS proxy of uniform c = 0.01.
2. **Same MRMS.** Embed one calibration key with the tuned strengths, measure the
   real MRMS (Metro, :func:`jaxmark.metrics.mrms`) against that of uniform
   c = 0.01 on the same key, and scale the tuned low band by the ratio (the MRMS
   is nearly proportional to c).
3. **EER** under the paper's attacks (the real, non-differentiable attacks of
   :data:`jaxmark.attacks.PAPER_ATTACKS`, similarity included), for uniform and
   for tuned strengths, on ``--keys`` evaluation keys (not the training key):
   H1 = D_L of the attacked marked meshes with their key; H0 = D_L of the same
   attacked coefficients (same patches) with ``--h0`` random watermark sequences
   (the paper's "many keys per patch group"); EER from Gaussian fits
   (:func:`jaxmark.scheme.statistics.gaussian_eer`). With so few H1 samples the
   EERs are indicative only; the JSON also has the raw D_L values.
4. **Adversarial** (:func:`jaxmark.tune.adversarial.compare`) on the uniform
   embedding of the first evaluation key: the MRMS at which the white-box and the
   no-key attacks defeat the detector, against paper noise and Taubin smoothing,
   and noise / smoothing scaled to the adversaries' MRMS.

    .venv/bin/python benchmarks/bench_tune.py --mesh fandisk
    .venv/bin/python benchmarks/bench_tune.py --mesh bunny --phases tune,eer

Results: benchmarks/results/tune/<mesh>.json (merged with an existing file, phase
by phase).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
MESHES = ROOT.parent / "shared" / "meshes"
FILES = {"bunny": "bunny.obj", "fandisk": "fandisk.obj"}
TRAIN_ATTACKS = ("B_noise_0.3", "C_noise_0.7", "E_taubin_2", "F_taubin_5")


def _log(msg):
    print(f"[{time.strftime('%H:%M:%S')}] {msg}", file=sys.stderr, flush=True)


def _analyse_attacked(mesh, key, params, attack, seed):
    """Attack the marked mesh and return the coefficients and patches the detector sees."""
    from jaxmark.scheme.analysis import Analyzer
    from jaxmark.scheme.keys import key_streams

    fn, kw = attack
    v, f = fn(np.asarray(mesh.vertices), np.asarray(mesh.faces), **kw, seed=seed)
    an = Analyzer(len(v), np.asarray(f), params)
    a = an.analyze(np.asarray(v)[an.vertices], key_streams(key), require_all=False)
    return a.coeffs, a.patch_ids


def _h1_h0(mesh, key, params, attack, seed, n_h0, c_vec):
    import jax

    from jaxmark.scheme.statistics import batch_detection_ratio, random_watermarks
    from jaxmark.scheme.watermark import detection_from_coeffs

    coeffs, ids = _analyse_attacked(mesh, key, params, attack, seed)
    det = detection_from_coeffs(coeffs, ids, key_streams_of(key), params)
    rw = random_watermarks(jax.random.key(seed + 12345), n_h0, coeffs.shape[0], params.n_high)
    d0, _ = batch_detection_ratio(coeffs, rw, c_vec, params.t_min, params.n_low, params.n_high)
    return det, np.asarray(d0)


def key_streams_of(key):
    from jaxmark.scheme.keys import key_streams

    return key_streams(key)


def phase_tune(mesh, params, args, out):
    from jaxmark.tune import tune
    from jaxmark.tune.strengths import build_problem

    t0 = time.perf_counter()
    problem = build_problem(mesh, [f"{args.mesh}-train-0"], params, attacks=TRAIN_ATTACKS)
    t_build = time.perf_counter() - t0
    t0 = time.perf_counter()
    tuned = tune(mesh, None, params, problem=problem, steps=args.steps, learning_rate=0.1,
                 n_samples=1, worst=args.worst, seed=0, progress_bar=False)  # fmt: skip
    t_tune = time.perf_counter() - t0
    path = ROOT / "benchmarks" / "results" / "tune" / f"{args.mesh}_tuned.json"
    tuned.save(path)
    out["tune"] = {
        "train_attacks": list(TRAIN_ATTACKS),
        "steps": args.steps,
        "worst": args.worst,
        "build_s": t_build,
        "tune_s": t_tune,
        "strengths_by_degree": list(tuned.strengths_by_degree),
        "budget_proxy": tuned.budget,
        "expected_proxy": tuned.expected_proxy,
        "start_margins": tuned.info["start_margins"],
        "final_margins": tuned.info["final_margins"],
        "objective_first_last": [
            tuned.info["history"]["objective"][0],
            tuned.info["history"]["objective"][-1],
        ],  # fmt: skip
        "saved": str(path.relative_to(ROOT)),
    }
    _log(f"tuned in {t_tune:.0f} s: c = {np.round(tuned.strengths_by_degree, 4).tolist()}")
    return tuned


def _embed(mesh, key, params, tuned=None):
    import contextlib

    from jaxmark import embed

    ctx = tuned.applied() if tuned is not None else contextlib.nullcontext()
    t0 = time.perf_counter()
    with ctx:
        marked, trace = embed(mesh, key, params, return_trace=True)
    return marked, trace, time.perf_counter() - t0


def phase_eer(mesh, params, args, out, tuned):
    from jaxmark.attacks import PAPER_ATTACKS
    from jaxmark.metrics import mrms
    from jaxmark.scheme.embedder import strengths
    from jaxmark.scheme.statistics import gaussian_eer

    v, f = np.asarray(mesh.vertices), np.asarray(mesh.faces)
    keys = [f"{args.mesh}-eval-{i}" for i in range(args.keys)]
    # Calibration: the same real MRMS as uniform c = 0.01, on the first key.
    mu, tr_u, t_u = _embed(mesh, keys[0], params)
    m_u = float(mrms(v, f, mu.vertices, f, n_samples=args.samples))
    mt, _, _ = _embed(mesh, keys[0], params, tuned)
    m_t = float(mrms(v, f, mt.vertices, f, n_samples=args.samples))
    ratio = m_u / m_t
    cal = tuned.scaled(ratio)
    _log(f"MRMS uniform {m_u:.3e}, tuned {m_t:.3e}: low band scaled by {ratio:.3f}")
    settings = {"uniform": None, "tuned": cal}
    marked = {"uniform": {keys[0]: (mu, tr_u, t_u)}, "tuned": {}}
    res = {"calibration": {"mrms_uniform": m_u, "mrms_tuned_before": m_t, "scale": ratio,
                           "strengths_by_degree": list(cal.strengths_by_degree)}}  # fmt: skip
    names = args.attacks.split(",") if args.attacks else list(PAPER_ATTACKS)
    for label, tun in settings.items():
        c_vec = strengths(params) if tun is None else tun.strengths()
        per = {"mrms": [], "embed_s": [], "attacks": {}}
        for key in keys:
            if key not in marked[label]:
                marked[label][key] = _embed(mesh, key, params, tun)
            mk, trace, dt = marked[label][key]
            per["mrms"].append(float(mrms(v, f, mk.vertices, f, n_samples=args.samples)))
            per["embed_s"].append(dt)
            _log(f"{label} {key}: embedded in {dt:.0f} s, MRMS {per['mrms'][-1]:.3e}")
        for name in names:
            h1, h0 = [], []
            for ik, key in enumerate(keys):
                mk = marked[label][key][0]
                for s in range(args.seeds):
                    import contextlib

                    ctx = tun.applied() if tun is not None else contextlib.nullcontext()
                    with ctx:
                        det, d0 = _h1_h0(mk, key, params, PAPER_ATTACKS[name], 1000 * ik + s,
                                         args.h0, c_vec)  # fmt: skip
                    h1.append(det.d_low)
                    h0.append(d0)
            h0 = np.concatenate(h0)
            h0 = h0[np.isfinite(h0)]
            h1a = np.asarray(h1)
            e = gaussian_eer(h0, h1a) if len(h1a) >= 2 else None
            per["attacks"][name] = {
                "d_low": h1,
                "h0_mean": float(h0.mean()),
                "h0_std": float(h0.std(ddof=1)),
                "log10_eer": None if e is None else float(e.log10_eer),
            }
            _log(f"{label} {name}: D_L {np.round(h1, 4).tolist()}, "
                 f"log10 EER {per['attacks'][name]['log10_eer']}")  # fmt: skip
        res[label] = per
    out["eer"] = res
    return marked["uniform"][keys[0]][0], keys[0]


def phase_adversarial(mesh, params, args, out, marked=None, key=None):
    from jaxmark.tune.adversarial import compare

    if marked is None:
        key = f"{args.mesh}-eval-0"
        marked, _, _ = _embed(mesh, key, params)
    t0 = time.perf_counter()
    res = compare(marked, key, params, steps=args.adv_steps, rounds=args.rounds,
                  measure=args.samples)  # fmt: skip
    res["time_s"] = time.perf_counter() - t0
    out["adversarial"] = res
    for name in ("white_box", "no_key", "noise", "taubin"):
        _log(f"{name}: defeats at MRMS {res[name].get('mrms')}")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--mesh", choices=sorted(FILES), required=True)
    p.add_argument("--phases", default="tune,eer,adversarial")
    p.add_argument("--steps", type=int, default=30, help="tuner steps")
    p.add_argument("--worst", type=float, default=0.0, help="worst-case weight of the tuner")
    p.add_argument("--keys", type=int, default=2, help="evaluation keys")
    p.add_argument("--seeds", type=int, default=1, help="attack seeds per key")
    p.add_argument("--h0", type=int, default=1000, help="random watermarks per attacked mesh")
    p.add_argument("--attacks", default="", help="comma-separated PAPER_ATTACKS (default all)")
    p.add_argument("--samples", type=int, default=50_000, help="Metro samples")
    p.add_argument("--adv-steps", type=int, default=40)
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "tune"))
    args = p.parse_args(argv)
    path = MESHES / FILES[args.mesh]
    if not path.exists():
        print(f"skip: {path} not available", file=sys.stderr)
        return 0
    import jaxmark
    from jaxmark import Params, load_mesh
    from jaxmark.tune import TunedStrengths

    mesh = load_mesh(path)
    params = Params()
    out_path = Path(args.out) / f"{args.mesh}.json"
    out_path.parent.mkdir(parents=True, exist_ok=True)
    out = json.loads(out_path.read_text()) if out_path.exists() else {}
    out["machine"] = {"cpus": os.cpu_count(), "platform": platform.platform(),
                      "jaxmark": jaxmark.__version__}  # fmt: skip
    phases = args.phases.split(",")
    tuned = None
    tuned_path = ROOT / "benchmarks" / "results" / "tune" / f"{args.mesh}_tuned.json"
    marked = key = None
    t_all = time.perf_counter()

    def save():
        out_path.write_text(json.dumps(out, indent=1, default=float) + "\n")

    if "tune" in phases:
        tuned = phase_tune(mesh, params, args, out)
        save()
    if "eer" in phases:
        tuned = tuned or TunedStrengths.load(tuned_path)
        marked, key = phase_eer(mesh, params, args, out, tuned)
        save()
    if "adversarial" in phases:
        phase_adversarial(mesh, params, args, out, marked, key)
        save()
    out["total_s"] = time.perf_counter() - t_all
    save()
    _log(f"wrote {out_path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
