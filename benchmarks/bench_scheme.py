"""End-to-end figures of the scheme on the shared meshes (issue: embedding and
blind detection that agree).

    python benchmarks/bench_scheme.py --out benchmarks/results/scheme.json \
        [--meshes bunny.obj,horse.ply,igea.ply,fandisk.obj] [--keys 10] \
        [--wrong-keys 200] [--h0-sequences 100000] [--analysis smoothed|surface]

Per mesh: for each of ``--keys`` keys, embed (timed; the first embed of the
process is "cold", it includes JAX compilation), D_L / D_H with the right key,
again after a random similarity transform, the MRMS (Metro's definition) of
the embedding; H0 with ``--wrong-keys`` full wrong keys (each its own patch
layout and watermark) on the marked and on the unmarked mesh; H0 with
``--h0-sequences`` random watermark sequences against the right key's
patches (the paper's protocol, vectorized), with the measured rate above the
thresholds for Pfa 1e-2 and 1e-3 beside the stated rate (the Gaussian of
the paper's Appendix C, and the detector's own saddlepoint tail); bit-identical output
for the same mesh, key and parameters; timings of the irreducible work (load,
smoothing, heat precompute, K heat solves; with ``--analysis surface``, the
analyzer's build and the key-independent preparation: volume frame, normalization,
spheroidal coordinates). Results are appended to the JSON
file mesh by mesh.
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

import jaxmark
from jaxmark import Params, detect, embed, load_mesh
from jaxmark.attacks import random_similarity
from jaxmark.mesh.geodesics import HeatGeodesics
from jaxmark.mesh.mesh_type import Mesh
from jaxmark.mesh.writers import save_mesh
from jaxmark.metrics import mrms
from jaxmark.scheme.analysis import Analyzer
from jaxmark.scheme.companding import detector_coefficients
from jaxmark.scheme.embedder import h0_mean, strengths
from jaxmark.scheme.keys import key_streams
from jaxmark.scheme.statistics import (
    batch_detection_ratio,
    random_watermarks,
    threshold_for_pfa,
)
from jaxmark.scheme.tail import threshold_for_pfa_saddlepoint
from jaxmark.scheme.watermark import analyzer_for, detection_from_coeffs

SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "meshes"


def _bytes(mesh: Mesh, tmp: Path) -> bytes:
    path = tmp / "cmp.ply"
    if path.exists():
        path.unlink()
    save_mesh(mesh, path)
    return path.read_bytes()


def irreducible(mesh: Mesh, params: Params) -> dict:
    if params.analysis == "surface":
        t0 = time.perf_counter()
        an = analyzer_for(mesh.n_vertices, np.asarray(mesh.faces), params)
        t_build = time.perf_counter() - t0
        x = np.array(mesh.vertices[an.vertices])
        t0 = time.perf_counter()
        an.prepare(x)
        return {"analyzer_build_s": t_build, "prepare_s": time.perf_counter() - t0}
    t0 = time.perf_counter()
    an = Analyzer(mesh.n_vertices, np.asarray(mesh.faces), params)
    t_build = time.perf_counter() - t0
    x = np.array(mesh.vertices[an.vertices])
    t0 = time.perf_counter()
    y = an.smoother(an.fill.lift @ x)
    t_smooth = time.perf_counter() - t0
    t0 = time.perf_counter()
    geo = HeatGeodesics(y, an.fill.faces)
    t_pre = time.perf_counter() - t0
    t0 = time.perf_counter()
    for s in range(params.n_patches):
        geo.distance(s * 97 % len(y))
    t_solve = time.perf_counter() - t0
    return {"analyzer_build_s": t_build, "smoothing_s": t_smooth,
            "heat_precompute_s": t_pre, "heat_solves_K_s": t_solve}  # fmt: skip


def h0_full(mesh: Mesh, params: Params, n: int, offset: int) -> list[dict]:
    an = analyzer_for(mesh.n_vertices, np.asarray(mesh.faces), params)
    x = np.array(mesh.vertices[an.vertices])
    pr = an.prepare(x)
    out = []
    for i in range(n):
        st = key_streams(f"wrong key {offset + i}")
        a = an.analyze(x, st, require_all=False, prepared=pr, with_maps=False)
        d = detection_from_coeffs(a.coeffs, a.patch_ids, st, params)
        out.append(d.as_dict())
    return out


def h0_batch(coeffs, params: Params, n: int, seed: int) -> dict:
    c = strengths(params)
    rw = random_watermarks(seed, n, coeffs.shape[0], params.n_high)
    coeffs = np.asarray(detector_coefficients(coeffs, params))  # what the lattice sees
    t0 = time.perf_counter()
    d_low, d_high = batch_detection_ratio(coeffs, rw, c, params.t_min, params.n_low, params.n_high)
    d_low = np.asarray(d_low)
    dt = time.perf_counter() - t0
    # sigma depends only on the coefficient magnitudes in S_L, which here depend on w
    # through |u'(1 - c w)| >= t_min; use the per-sequence sigma via the right-key formula
    # on the same coefficients (t_min membership differs by at most the c-band).
    a = np.abs(coeffs[:, :])
    from jaxmark.scheme.statistics import band_masks

    low, _ = band_masks(params.n_high, params.n_low, params.n_high)
    sel = (a >= params.t_min / (1 - params.strength)) & low[None, :]
    sigma = float(np.sqrt((a[sel] ** 2).sum() / 12) / a[sel].sum())
    rates = {}
    for pfa in (1e-2, 1e-3):
        thr = float(threshold_for_pfa(pfa, sigma, h0_mean(params)))
        # The detector's own statement (``detect``'s threshold_low): the saddlepoint
        # tail of D_L with the coefficients' own weights, on the same coefficients.
        thr_sp = float(threshold_for_pfa_saddlepoint(pfa, a, sel, c[None, :]))
        rates[str(pfa)] = {"threshold": thr, "measured": float(np.mean(d_low >= thr)),
                           "threshold_saddlepoint": thr_sp,
                           "measured_saddlepoint": float(np.mean(d_low >= thr_sp))}  # fmt: skip
    return {"n": n, "seconds": dt, "mean": float(d_low.mean()), "std": float(d_low.std()),
            "sigma_stated": sigma, "rates": rates}  # fmt: skip


def run_mesh(name: str, args, tmp: Path) -> dict:
    params = Params(
        analysis=args.analysis, lattice_floor=args.lattice_floor, high_band=not args.no_high_band
    )
    t0 = time.perf_counter()
    mesh = load_mesh(SHARED / name)
    t_load = time.perf_counter() - t0
    res = {"mesh": name, "analysis": args.analysis, "n_vertices": mesh.n_vertices,
           "n_faces": mesh.n_faces, "load_s": t_load,
           "irreducible": irreducible(mesh, params), "keys": []}  # fmt: skip
    diag = float(np.linalg.norm(mesh.vertices.max(0) - mesh.vertices.min(0)))
    first_marked = None
    for i in range(args.keys):
        key = f"bench key {i}"
        t0 = time.perf_counter()
        marked, trace = embed(mesh, key, params, return_trace=True)
        t_embed = time.perf_counter() - t0
        t0 = time.perf_counter()
        det = detect(marked, key, params)
        t_detect = time.perf_counter() - t0
        vs, fs = random_similarity(np.asarray(marked.vertices), np.asarray(marked.faces), seed=i)
        det_sim = detect(Mesh(vertices=vs, faces=fs), key, params)
        m = mrms(mesh.vertices, mesh.faces, marked.vertices, marked.faces, seed=i)
        row = {
            "key": i, "embed_s": t_embed, "detect_s": t_detect,
            "iterations": len(trace.d_low) - 1, "trace_d_low": trace.d_low,
            "d_low": det.d_low, "d_high": det.d_high,
            "log10_pfa_low": det.log10_pfa_low, "log10_pfa_high": det.log10_pfa_high,
            "n_low": det.n_low, "n_high": det.n_high,
            "d_low_similarity": det_sim.d_low, "d_high_similarity": det_sim.d_high,
            "mrms": float(m), "vertex_rms_rel": float(
                np.sqrt(((marked.vertices - mesh.vertices) ** 2).sum(1).mean()) / diag),
        }  # fmt: skip
        print(json.dumps({k: v for k, v in row.items() if k != "trace_d_low"}), flush=True)
        res["keys"].append(row)
        if i == 0:
            first_marked = marked
            if args.repeat_check:
                again = embed(mesh, key, params)
                res["bit_identical"] = _bytes(marked, tmp) == _bytes(again, tmp)
                print("bit identical:", res["bit_identical"], flush=True)
    if args.wrong_keys:
        for label, target in (("marked", first_marked), ("unmarked", mesh)):
            t0 = time.perf_counter()
            rows = h0_full(target, params, args.wrong_keys, 0 if label == "marked" else 10**6)
            d = np.array([r["d_low"] for r in rows])
            sig = np.array([r["sigma_low"] for r in rows])
            mean0 = h0_mean(params)
            thr = {p: np.asarray(threshold_for_pfa(p, sig, mean0)) for p in (1e-2, 1e-3)}
            res[f"h0_full_{label}"] = {
                "n": len(d), "seconds": time.perf_counter() - t0,
                "mean": float(np.nanmean(d)), "std": float(np.nanstd(d)),
                "rates": {str(p): float(np.mean(d >= thr[p])) for p in thr},
                # The detector's own statement: the share of keys whose stated Pfa
                # (saddlepoint, ``Detection.log10_pfa_low``) is at or below p.
                "rates_detector": {str(p): float(np.mean([r["log10_pfa_low"] <= np.log10(p)
                                                          for r in rows])) for p in thr},
                "false_detections_at_pfa_1e-9": int(sum(r["watermarked"] for r in rows)),
            }  # fmt: skip
            print(label, json.dumps(res[f"h0_full_{label}"]), flush=True)
    if args.h0_sequences:
        an = analyzer_for(mesh.n_vertices, np.asarray(first_marked.faces), params)
        xm = np.array(first_marked.vertices[an.vertices])
        a = an.analyze(xm, key_streams("bench key 0"), with_maps=False)
        res["h0_batch_marked"] = h0_batch(a.coeffs, params, args.h0_sequences, 12345)
        print("batch", json.dumps(res["h0_batch_marked"]), flush=True)
    return res


def main():
    global SHARED
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="benchmarks/results/scheme.json")
    ap.add_argument("--meshes", default="fandisk.obj,bunny.obj,horse.ply,igea.ply")
    ap.add_argument("--keys", type=int, default=10)
    ap.add_argument("--wrong-keys", type=int, default=200)
    ap.add_argument("--h0-sequences", type=int, default=100000)
    ap.add_argument("--repeat-check", action=argparse.BooleanOptionalAction, default=True)
    ap.add_argument("--shared", default=str(SHARED), help="folder of the reference meshes")
    ap.add_argument("--analysis", default="smoothed", choices=("smoothed", "surface"))
    ap.add_argument("--lattice-floor", type=float, default=0.0, help="Params.lattice_floor u0")
    ap.add_argument("--no-high-band", action="store_true", help="Params(high_band=False)")
    args = ap.parse_args()
    SHARED = Path(args.shared)
    if not SHARED.exists():
        print(f"skipped: {SHARED} not found", file=sys.stderr)
        return 0
    out = Path(args.out)
    results = json.loads(out.read_text()) if out.exists() else {}
    results["machine"] = {"nproc": os.cpu_count(), "python": platform.python_version(),
                          "jax": __import__("jax").__version__, "platform": platform.platform(),
                          "jaxmark": jaxmark.__version__}  # fmt: skip
    results.setdefault("meshes", {})
    tmp = out.parent / f".tmp_bench_{os.getpid()}"  # runs side by side do not share it
    tmp.mkdir(parents=True, exist_ok=True)
    for name in args.meshes.split(","):
        results["meshes"][name] = run_mesh(name, args, tmp)
        out.write_text(json.dumps(results, indent=1))
    for f in tmp.iterdir():
        f.unlink()
    tmp.rmdir()
    return 0


if __name__ == "__main__":
    sys.exit(main())
