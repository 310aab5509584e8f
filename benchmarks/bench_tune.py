"""Benchmark: the strength tuner and the adversarial attacks on the shared meshes.

For each mesh (bunny, fandisk from ../shared/meshes; skipped when absent), with
the paper's parameters (K = 7, N_L = 5, N_H = 12, c = 0.01):

1. **EER, tuned against uniform at the same MRMS** (phase ``eer``). For each of
   ``--keys`` keys (a key whose K patches cannot be placed is skipped): embed
   with uniform c = 0.01; tune c_1..c_5 for that key (:func:`jaxmark.tune.tune`,
   differentiable paper noise B, C and Taubin E, F, each followed by a random
   similarity) at the realized MRMS proxy of the uniform embedding (the tuner
   is per key: the embedder knows the key); embed with the tuned strengths. Both
   real MRMS (Metro, :func:`jaxmark.metrics.mrms`) are recorded. Then the paper's
   attacks (the real, non-differentiable ones of
   :data:`jaxmark.attacks.PAPER_ATTACKS`, similarity included): H1 = D_L of the
   attacked marked mesh with its key; H0 = D_L of the same attacked coefficients
   (same patches) with ``--h0`` random watermark sequences (the paper's "many keys
   per patch group"); EER from Gaussian fits
   (:func:`jaxmark.scheme.statistics.gaussian_eer`). With so few H1 samples the
   EERs are indicative only; the JSON also has every D_L.
2. **Adversarial** (phase ``adversarial``, :func:`jaxmark.tune.adversarial.compare`)
   on the uniform embedding of the first key: the MRMS at which the white-box and
   the no-key attacks defeat the detector, against paper noise and Taubin
   smoothing, and noise / smoothing scaled to the adversaries' MRMS.

    .venv/bin/python benchmarks/bench_tune.py --mesh fandisk
    .venv/bin/python benchmarks/bench_tune.py --mesh bunny --phases eer --keys 2

Results: benchmarks/results/tune/<mesh>.json (phases merged into an existing
file) and the tuned strengths of each key, <mesh>_<key>_tuned.json.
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
    a = an.analyze(np.asarray(v)[an.vertices], key_streams(key), require_all=False, with_maps=False)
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


def _tune_for(mesh, key, params, args):
    from jaxmark.tune import tune
    from jaxmark.tune.strengths import build_problem

    t0 = time.perf_counter()
    problem = build_problem(mesh, key, params, attacks=TRAIN_ATTACKS)
    t_build = time.perf_counter() - t0
    t0 = time.perf_counter()
    tuned = tune(mesh, None, params, problem=problem, steps=args.steps, learning_rate=0.1,
                 n_samples=1, worst=args.worst, seed=0, progress_bar=False)  # fmt: skip
    info = {
        "build_s": t_build,
        "tune_s": time.perf_counter() - t0,
        "strengths_by_degree": list(tuned.strengths_by_degree),
        "budget_realized_proxy": tuned.budget,
        "realized_proxy": tuned.info["realized_proxy"],
        "model_margins_start": tuned.info["start_margins"],
        "model_margins_end": tuned.info["final_margins"],
    }
    _log(f"{key}: tuned in {info['tune_s']:.0f} s: c = "
         f"{np.round(tuned.strengths_by_degree[: params.n_low + 1], 4).tolist()}, model margins "
         f"{np.round(info['model_margins_start'], 3).tolist()} -> "
         f"{np.round(info['model_margins_end'], 3).tolist()}")  # fmt: skip
    return tuned, info


def _embed(mesh, key, params, tuned=None):
    from jaxmark import embed

    p = params if tuned is None else tuned.params(params)
    t0 = time.perf_counter()
    marked, trace = embed(mesh, key, p, return_trace=True)
    return marked, trace, time.perf_counter() - t0


def phase_eer(mesh, params, args, out, save=None):
    """Per key: embed with c = 0.01, tune for that key at the same realized MRMS proxy,
    embed with the tuned strengths; then the real attacks, H1 and H0."""
    from jaxmark import PatchError
    from jaxmark.attacks import PAPER_ATTACKS
    from jaxmark.metrics import mrms
    from jaxmark.scheme.embedder import strengths
    from jaxmark.scheme.statistics import gaussian_eer

    v, f = np.asarray(mesh.vertices), np.asarray(mesh.faces)
    names = args.attacks.split(",") if args.attacks else list(PAPER_ATTACKS)
    res = {"train_attacks": list(TRAIN_ATTACKS), "steps": args.steps, "worst": args.worst,
           "match_mrms": args.match_mrms,
           "keys": [], "skipped_keys": [], "tuning": {}}  # fmt: skip
    per = {lab: {"mrms": [], "embed_s": [], "raw": {n: ([], []) for n in names}}
           for lab in ("uniform", "tuned")}  # fmt: skip
    first = None
    res["failures"] = []

    def summarize():
        """Gaussian-fit EER per attack from the H1 D_L (NaN = an attacked mesh that could
        not be analysed, a miss, left out of the fit and counted) and the H0 batch."""
        for lab in ("uniform", "tuned"):
            attacks = {}
            for name in names:
                h1 = np.asarray(per[lab]["raw"][name][0], dtype=float)
                h0 = np.concatenate([np.zeros(0), *per[lab]["raw"][name][1]])
                h0 = h0[np.isfinite(h0)]
                ok = h1[np.isfinite(h1)]
                e = gaussian_eer(h0, ok) if len(ok) >= 2 and len(h0) >= 2 else None
                attacks[name] = {
                    "d_low": [None if not np.isfinite(x) else float(x) for x in h1],
                    "n_failed": int((~np.isfinite(h1)).sum()),
                    "h0_mean": float(h0.mean()) if len(h0) else None,
                    "h0_std": float(h0.std(ddof=1)) if len(h0) > 1 else None,
                    "log10_eer": None if e is None else float(e.log10_eer),
                }
            res[lab] = {"mrms": per[lab]["mrms"], "embed_s": per[lab]["embed_s"],
                        "attacks": attacks}  # fmt: skip
        out["eer"] = res

    i = 0
    while len(res["keys"]) < args.keys and i < args.keys + 4:
        key = f"{args.mesh}-eval-{i}"
        i += 1
        try:
            mu = _embed(mesh, key, params)
        except PatchError as exc:
            res["skipped_keys"].append([key, str(exc)])
            _log(f"{key}: skipped ({exc})")
            continue
        tuned, info = _tune_for(mesh, key, params, args)
        mt = _embed(mesh, key, params, tuned)
        if args.match_mrms:
            # The tuner holds the MRMS proxy; the real (Metro) MRMS of the tuned embedding
            # differs. Scale the tuned band so that it matches the uniform embedding's real
            # MRMS (MRMS ~ linear in c), re-embed, and record both.
            m_u = float(mrms(v, f, mu[0].vertices, f, n_samples=args.samples))
            for _ in range(args.match_mrms):
                m_t = float(mrms(v, f, mt[0].vertices, f, n_samples=args.samples))
                factor = m_u / m_t
                info.setdefault("mrms_matching", []).append(
                    {"uniform": m_u, "tuned": m_t, "factor": factor})  # fmt: skip
                tuned = tuned.scaled(factor)
                mt = _embed(mesh, key, params, tuned)
            info["strengths_by_degree_matched"] = list(tuned.strengths_by_degree)
            _log(f"{key}: tuned strengths scaled to the uniform MRMS {m_u:.3e} "
                 f"(factors {[round(x['factor'], 3) for x in info['mrms_matching']]})")  # fmt: skip
        res["keys"].append(key)
        res["tuning"][key] = info
        tuned.save(Path(args.out) / f"{args.mesh}_{key}_tuned.json")
        for lab, (mk, _, dt), tun in (("uniform", mu, None), ("tuned", mt, tuned)):
            per[lab]["mrms"].append(float(mrms(v, f, mk.vertices, f, n_samples=args.samples)))
            per[lab]["embed_s"].append(dt)
            p = params if tun is None else tun.params(params)
            c_vec = strengths(p)
            for name in names:
                for s in range(args.seeds):
                    try:
                        det, d0 = _h1_h0(mk, key, p, PAPER_ATTACKS[name], 1000 * i + s,
                                         args.h0, c_vec)  # fmt: skip
                        d1 = det.d_low
                    except ValueError as exc:  # the attacked mesh could not be analysed
                        d1, d0 = float("nan"), np.zeros(0)
                        res["failures"].append([key, lab, name, 1000 * i + s, str(exc)])
                        _log(f"{key} {lab} {name} seed {1000 * i + s}: analysis failed: {exc}")
                    per[lab]["raw"][name][0].append(d1)
                    per[lab]["raw"][name][1].append(d0)
            last = ", ".join(f"{n[:1]} {per[lab]['raw'][n][0][-1]:.3f}" for n in names)
            _log(f"{key} {lab}: MRMS {per[lab]['mrms'][-1]:.3e}, D_L {last}")
        if first is None:
            first = (mu[0], key)
        summarize()
        if save is not None:  # keys done so far are kept if a later one fails
            save()
    summarize()
    for name in names:
        u, t = res["uniform"]["attacks"][name], res["tuned"]["attacks"][name]
        mu_, mt_ = (np.nanmean(np.array(x["d_low"], dtype=float)) for x in (u, t))
        _log(f"{name}: mean D_L {mu_:.4f} -> {mt_:.4f}, "
             f"log10 EER {u['log10_eer']} -> {t['log10_eer']}")  # fmt: skip
    return first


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
    p.add_argument("--phases", default="eer,adversarial")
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
    p.add_argument("--match-mrms", type=int, default=0, metavar="N",
                   help="scale the tuned strengths N times so that the tuned embedding's "
                        "real MRMS matches the uniform one's (0: compare at the tuner's "
                        "proxy)")  # fmt: skip
    args = p.parse_args(argv)
    path = MESHES / FILES[args.mesh]
    if not path.exists():
        print(f"skip: {path} not available", file=sys.stderr)
        return 0
    import jaxmark
    from jaxmark import Params, load_mesh

    mesh = load_mesh(path)
    params = Params()
    out_path = Path(args.out) / f"{args.mesh}.json"
    out_path.parent.mkdir(parents=True, exist_ok=True)
    out = json.loads(out_path.read_text()) if out_path.exists() else {}
    out["machine"] = {"cpus": os.cpu_count(), "platform": platform.platform(),
                      "jaxmark": jaxmark.__version__}  # fmt: skip
    phases = args.phases.split(",")
    marked = key = None
    t_all = time.perf_counter()

    def save():
        out_path.write_text(json.dumps(out, indent=1, default=float) + "\n")

    if "eer" in phases:
        marked, key = phase_eer(mesh, params, args, out, save)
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
