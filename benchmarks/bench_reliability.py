"""The weighted detector (issue 15, first candidate) against D_L, under noise and Taubin.

    .venv/bin/python benchmarks/bench_reliability.py                 # bunny, fandisk
    .venv/bin/python benchmarks/bench_reliability.py --keys 3 --wrong-keys 20

Per mesh (default ``Params()``: the smoothed analysis, the default strength) and key:
embed, then for the marked mesh and each attack (LIRIS noise 0.1%, the paper's
noise 0.3/0.7/0.9% and Taubin 2, each as in ``jaxmark.attacks``; seed = the key's
index) analyse with the right key and state log10 Pfa of

* ``D_L``: the paper's detection ratio (the default detector);
* ``D_W``: the weighted statistic of :mod:`jaxmark.scheme.reliability` on D_L's band,
  tilt weights, s estimated blindly (what ``Params(detector="weighted")`` decides on);
* ``D_W defl``: the same with the deflection weights g / Var0;
* ``D_W both``: the same over both bands (degrees 1..N_H);
* ``D_W oracle``: on D_L's band with s the measured spread of u(attacked) - u(marked)
  (not a detector: how much the blind s loses).

H0: wrong keys (full blind analyses, ``--wrong-keys`` per mesh, spread over the keys
and conditions) and ``--sequences`` random watermark sequences per (key, condition)
against the right key's patches (:func:`jaxmark.scheme.h0_sequences.random_watermarks`),
each with its own stated Pfa; the measured rate of stated Pfa <= 1e-2 and <= 1e-3.

Writes ``benchmarks/results/reliability/records.jsonl`` (one line per mesh, key and
condition; resumable), ``reliability.json`` and ``reliability.md``. Marked meshes are
cached in ``/tmp/jaxmark-reliability`` (``--cache``), never in the repository.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "meshes"
OUT = ROOT / "benchmarks" / "results" / "reliability"
CONDITIONS = ("none", "noise_0.1", "B_noise_0.3", "C_noise_0.7", "D_noise_0.9", "E_taubin_2")
VARIANTS = ("D_L", "D_W", "D_W defl", "D_W both", "D_W oracle")


def _attack(name, vertices, faces, seed):
    from jaxmark.attacks import LIRIS_ATTACKS, PAPER_ATTACKS

    fn, kw = {**PAPER_ATTACKS, **LIRIS_ATTACKS}[name]
    v, f = fn(np.asarray(vertices), np.asarray(faces), **kw, seed=seed)
    assert np.array_equal(np.asarray(f), np.asarray(faces)), "attack changed connectivity"
    return np.asarray(v)


@jax.jit
def _h0_block(coeffs, wb, c, t_min, omega, low):
    """Per random sequence: D_L and D_W on the low band with their saddlepoint ln Pfa."""
    from jaxmark.scheme.detection_ratio import band_ratio, quantization_residuals
    from jaxmark.scheme.tail import log_tail_saddlepoint

    a = jnp.abs(coeffs)

    def one(w):
        _, _, v, inl = quantization_residuals(coeffs, w, c, t_min)
        sel = inl & low[None, :]
        ratio = jnp.where(sel, 1.0 - v, 0.0)
        out = []
        for wt, s in ((a, sel), (omega, sel & (omega > 0))):
            n, d, _ = band_ratio(wt, ratio, s)
            lp = log_tail_saddlepoint(jnp.where(n > 0, d, 1.0), wt, s, c)
            out += [d, jnp.where(n > 0, lp, 0.0)]
        return tuple(out)

    return jax.vmap(one)(wb)


def _stats(an, a, streams, params, s_oracle=None):
    """The four variants' (D, log10 Pfa, count, n_eff) on one analysis with maps."""
    from jaxmark.scheme import reliability as R
    from jaxmark.scheme.embedder import ratios, strengths, watermarks

    w = watermarks(streams, params)[np.asarray(a.patch_ids)]
    c = strengths(params)[None, :]
    base = ratios(a.coeffs, w, params)
    t0 = time.perf_counter()
    s_hat = R.noise_scale(a.jacobi[2], an.faces)
    norms = R.row_norms(a.maps, an.rows, a.coeffs.shape[1])
    out = {
        "D_L": dict(
            d=float(base.d_low), lp=float(base.log10_pfa_low), n=int(base.n_low_used), n_eff=None
        )
    }
    omega = None
    for name, s, band, weighting in (
        ("D_W", s_hat, "low", "tilt"),
        ("D_W defl", s_hat, "low", "deflection"),
        ("D_W both", s_hat, "both", "tilt"),
        ("D_W oracle", s_oracle, "low", "tilt"),
    ):
        if s is None:
            continue
        om = R.reliability_weights(a.coeffs, norms, s, c, weighting=weighting)
        st, _ = R.weighted_ratio(
            a.coeffs, w, c, params.t_min, om, params.n_low, params.n_high, band
        )
        out[name] = dict(
            d=float(st.d), lp=float(st.log10_pfa), n=int(st.count), n_eff=float(st.n_eff)
        )
        if name == "D_W":
            omega = np.asarray(om)
    t_w = time.perf_counter() - t0
    return out, s_hat, omega, c, t_w


def run_key(mesh_name, mesh, key_index, args, params, records, fh):
    from jaxmark.scheme.bands import band_masks
    from jaxmark.scheme.h0_sequences import random_watermarks
    from jaxmark.scheme.keys import key_streams
    from jaxmark.scheme.watermark import analyzer_for, embed

    key = f"reliability-{key_index}"
    streams = key_streams(key)
    cache = Path(args.cache) / f"{Path(mesh_name).stem}-{key_index}.npy"
    t0 = time.perf_counter()
    if cache.exists():
        xm = np.load(cache)
        t_embed = None
    else:
        xm = np.asarray(embed(mesh, key, params).vertices)
        t_embed = time.perf_counter() - t0
        cache.parent.mkdir(parents=True, exist_ok=True)
        np.save(cache, xm)
    an = analyzer_for(mesh.n_vertices, mesh.faces, params)
    am = an.analyze(xm[an.vertices], streams, require_all=False, with_maps=False)
    low = band_masks(params.n_high, params.n_low, params.n_high)[0]
    n_wrong = -(-args.wrong_keys // (args.keys * len(CONDITIONS)))
    for ci, cond in enumerate(CONDITIONS):
        if (mesh_name, key_index, cond) in records:
            continue
        rec = {"mesh": mesh_name, "key": key_index, "condition": cond, "embed_s": t_embed}
        x = xm if cond == "none" else _attack(cond, xm, mesh.faces, seed=key_index)
        x = x[an.vertices]
        t = time.perf_counter()
        pr = an.prepare(x)
        a = an.analyze(x, streams, require_all=False, prepared=pr, with_maps=False)
        rec["analysis_s"] = time.perf_counter() - t
        t = time.perf_counter()
        a = an.with_maps(a)
        rec["maps_s"] = time.perf_counter() - t
        du = a.jacobi[2] - am.jacobi[2]
        s_or = float(np.std(du - du.mean())) if cond != "none" else None
        stats, s_hat, omega, c, t_w = _stats(an, a, streams, params, s_or)
        rec.update(right=stats, s_hat=s_hat, s_oracle=s_or, weights_s=t_w)
        # H0: random sequences against the right key's patches
        t = time.perf_counter()
        rw = random_watermarks(
            1000 * key_index + ci, args.sequences, len(a.patch_ids), params.n_high
        )
        cols = {k: [] for k in ("dl", "lpl", "dw", "lpw")}
        coeffs = jnp.asarray(a.coeffs)
        cj, om = jnp.asarray(np.broadcast_to(c, a.coeffs.shape)), jnp.asarray(omega)
        for start in range(0, args.sequences, args.block):
            wb = rw.materialize(start, min(start + args.block, args.sequences))
            res = _h0_block(coeffs, wb, cj, params.t_min, om, jnp.asarray(low))
            for k, r in zip(cols, res, strict=True):
                cols[k].append(np.asarray(r))
        cols = {k: np.concatenate(v) for k, v in cols.items()}
        rec["h0_seq_s"] = time.perf_counter() - t
        rec["seq"] = {
            "n": int(args.sequences),
            **{
                f"{nm}_le_{e}": int(np.sum(cols[lp] / math.log(10) <= -e))
                for nm, lp in (("D_L", "lpl"), ("D_W", "lpw"))
                for e in (2, 3)
            },
            "D_L_min_lp": float(np.min(cols["lpl"]) / math.log(10)),
            "D_W_min_lp": float(np.min(cols["lpw"]) / math.log(10)),
            "D_L_mean": float(np.nanmean(cols["dl"])),
            "D_W_mean": float(np.nanmean(cols["dw"])),
        }
        # H0: wrong keys (full blind analyses on this mesh)
        t = time.perf_counter()
        wrong = []
        for j in range(n_wrong):
            ws = key_streams(f"wrong-{key_index}-{cond}-{j}")
            aw = an.analyze(x, ws, require_all=False, prepared=pr, with_maps=True)
            st, *_ = _stats(an, aw, ws, params)
            wrong.append(st)
        rec["wrong"] = wrong
        rec["wrong_s"] = time.perf_counter() - t
        records[(mesh_name, key_index, cond)] = rec
        fh.write(json.dumps(rec) + "\n")
        fh.flush()
        r = rec["right"]
        print(
            f"{mesh_name} key {key_index} {cond}: D_L {r['D_L']['d']:.3f} ({r['D_L']['lp']:.1f})"
            f"  D_W {r['D_W']['d']:.3f} ({r['D_W']['lp']:.1f})  s_hat {s_hat:.2e}"
            f"  [{rec['analysis_s']:.1f}+{rec['maps_s']:.1f} s, H0 {rec['h0_seq_s']:.1f} s,"
            f" wrong {rec['wrong_s']:.1f} s]",
            flush=True,
        )


def _med(xs):
    xs = [x for x in xs if x is not None and not math.isnan(x)]
    return float(np.median(xs)) if xs else math.nan


def summarize(records: list[dict]) -> dict:
    meshes = sorted({r["mesh"] for r in records})
    right = {}
    for m in meshes:
        for cond in CONDITIONS:
            rs = [r for r in records if r["mesh"] == m and r["condition"] == cond]
            if not rs:
                continue
            cell = {"keys": len(rs)}
            for v in VARIANTS:
                got = [r["right"][v] for r in rs if v in r["right"]]
                if got:
                    cell[v] = {
                        "median_d": _med([g["d"] for g in got]),
                        "median_log10_pfa": _med([g["lp"] for g in got]),
                        "log10_pfa": [g["lp"] for g in got],
                        "detected_1e-9": sum(g["lp"] <= -9 for g in got),
                        "median_n_eff": _med([g["n_eff"] for g in got]),
                    }
            cell["s_hat"] = _med([r["s_hat"] for r in rs])
            cell["s_oracle"] = _med([r["s_oracle"] for r in rs])
            right[f"{m}|{cond}"] = cell
    h0 = {}
    for m in meshes + ["all"]:
        rs = [r for r in records if m == "all" or r["mesh"] == m]
        wrong = [w for r in rs for w in r["wrong"]]
        n_seq = sum(r["seq"]["n"] for r in rs)
        cell = {"wrong_keys": len(wrong), "sequences": n_seq}
        for v in ("D_L", "D_W"):
            lps = [w[v]["lp"] for w in wrong]
            cell[v] = {
                "wrong_le_1e-2": sum(lp <= -2 for lp in lps),
                "wrong_le_1e-3": sum(lp <= -3 for lp in lps),
                "wrong_min_log10_pfa": min(lps) if lps else math.nan,
                "wrong_max_d": max((w[v]["d"] for w in wrong), default=math.nan),
                "seq_le_1e-2": sum(r["seq"][f"{v}_le_2"] for r in rs),
                "seq_le_1e-3": sum(r["seq"][f"{v}_le_3"] for r in rs),
                "seq_min_log10_pfa": min(r["seq"][f"{v}_min_lp"] for r in rs),
            }
            for e in (2, 3):
                cell[v][f"seq_rate_1e-{e}"] = cell[v][f"seq_le_1e-{e}"] / max(n_seq, 1)
        h0[m] = cell
    cost = {}
    for m in meshes:
        rs = [r for r in records if r["mesh"] == m]
        cost[m] = {
            k: _med([r[k] for r in rs])
            for k in ("embed_s", "analysis_s", "maps_s", "weights_s", "h0_seq_s")
        }
        nw = sum(len(r["wrong"]) for r in rs)
        cost[m]["wrong_key_s"] = sum(r["wrong_s"] for r in rs) / max(nw, 1)
    return {"right": right, "h0": h0, "cost": cost}


def markdown(rep: dict) -> str:
    s = rep["summary"]
    lines = [
        "# The weighted detector against D_L (issue 15, first candidate)",
        "",
        f"Command: `{rep['command']}`; {rep['machine']}; load average before "
        f"{rep['load_before']}, after {rep['load_after']}; wall {rep['wall_s']:.0f} s.",
        "",
        "Default `Params()` (smoothed analysis, c = 0.01). D_W: the low band, tilt weights",
        "(K0'(lambda) = E1[v]) with s estimated blindly (`Params(detector='weighted')`);",
        "D_W defl: deflection weights g(rho) / Var0(v); D_W both: tilt, degrees 1..N_H;",
        "D_W oracle: tilt, s = the measured spread of the attack in u (not blind).",
        "",
        "## Right key: median log10 Pfa over the keys (detected at 1e-9 / keys)",
        "",
        "| mesh | condition | keys | D_L | D_W | D_W defl | D_W both | D_W oracle"
        " | median D_L / D_W | n_eff D_W | s_hat | s oracle |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for k, cell in s["right"].items():
        m, cond = k.split("|")

        def f(v, cell=cell):
            if v not in cell:
                return "-"
            c = cell[v]
            return f"{c['median_log10_pfa']:.1f} ({c['detected_1e-9']}/{cell['keys']})"

        lines.append(
            f"| {m} | {cond} | {cell['keys']} | {f('D_L')} | {f('D_W')} | {f('D_W defl')} | "
            f"{f('D_W both')} | "
            f"{f('D_W oracle')} | {cell['D_L']['median_d']:.3f} / {cell['D_W']['median_d']:.3f}"
            f" | {cell['D_W']['median_n_eff']:.1f} | {cell['s_hat']:.2e} | "
            f"{cell['s_oracle']:.2e} |"
        )
    lines += [
        "",
        "Per key (log10 Pfa, D_L / D_W):",
        "",
    ]
    for k, cell in s["right"].items():
        pairs = ", ".join(
            f"{a:.1f}/{b:.1f}"
            for a, b in zip(cell["D_L"]["log10_pfa"], cell["D_W"]["log10_pfa"], strict=True)
        )
        lines.append(f"- {k.replace('|', ' ')}: {pairs}")
    lines += [
        "",
        "## H0: stated Pfa against the measured rate",
        "",
        "| mesh | statistic | wrong keys | wrong <= 1e-2 | wrong <= 1e-3 | min log10 Pfa (wrong)"
        " | sequences | rate at 1e-2 | rate at 1e-3 | min log10 Pfa (seq) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for m, cell in s["h0"].items():
        for v in ("D_L", "D_W"):
            c = cell[v]
            lines.append(
                f"| {m} | {v} | {cell['wrong_keys']} | {c['wrong_le_1e-2']} | "
                f"{c['wrong_le_1e-3']} | {c['wrong_min_log10_pfa']:.2f} | {cell['sequences']} | "
                f"{c['seq_rate_1e-2']:.2e} | {c['seq_rate_1e-3']:.2e} | "
                f"{c['seq_min_log10_pfa']:.2f} |"
            )
    lines += [
        "",
        "## Cost (median seconds per analysis)",
        "",
        "| mesh | embed | analysis (coefficients) | maps B (weighted only) | weights + D_W |"
        " H0 sequences | one wrong key (with maps) |",
        "|---|---|---|---|---|---|---|",
    ]
    for m, c in s["cost"].items():
        lines.append(
            f"| {m} | {c['embed_s']:.1f} | {c['analysis_s']:.2f} | {c['maps_s']:.2f} | "
            f"{c['weights_s']:.3f} | {c['h0_seq_s']:.1f} | {c['wrong_key_s']:.2f} |"
        )
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--meshes", default="bunny.obj,fandisk.obj")
    ap.add_argument("--keys", type=int, default=4)
    ap.add_argument("--wrong-keys", type=int, default=24, help="per mesh, at least")
    ap.add_argument("--sequences", type=int, default=10_000, help="per key and condition")
    ap.add_argument("--block", type=int, default=1000)
    ap.add_argument("--shared", default=str(SHARED))
    ap.add_argument("--out", default=str(OUT))
    ap.add_argument("--cache", default="/tmp/jaxmark-reliability")
    args = ap.parse_args(argv)
    jax.config.update("jax_enable_x64", True)
    from benchmarks._machine import cpu_model
    from jaxmark.mesh.io import load_mesh
    from jaxmark.scheme.params import Params

    shared = Path(args.shared)
    if not shared.exists():
        print(f"{shared} absent: nothing to do")
        return 0
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    load_before = os.getloadavg()
    t0 = time.perf_counter()
    params = Params()
    path = out / "records.jsonl"
    records = {}
    if path.exists():
        for line in path.read_text().splitlines():
            r = json.loads(line)
            records[(r["mesh"], r["key"], r["condition"])] = r
    with path.open("a") as fh:
        for mesh_name in args.meshes.split(","):
            mesh = load_mesh(shared / mesh_name)
            for k in range(args.keys):
                run_key(mesh_name, mesh, k, args, params, records, fh)
    rep = {
        "command": "python benchmarks/bench_reliability.py " + " ".join(argv or sys.argv[1:]),
        "machine": f"{cpu_model()}, {os.cpu_count()} cores",
        "load_before": [round(x, 2) for x in load_before],
        "load_after": [round(x, 2) for x in os.getloadavg()],
        "wall_s": time.perf_counter() - t0,
        "params": params.to_dict(),
        "summary": summarize(list(records.values())),
    }
    (out / "reliability.json").write_text(json.dumps(rep, indent=1) + "\n")
    (out / "reliability.md").write_text(markdown(rep))
    print(markdown(rep))
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    raise SystemExit(main())
