"""Benchmark of the grid transforms of :mod:`jaxmark.spheroidal` against ducc0.

Run::

    .venv/bin/python benchmarks/bench_transforms.py --out benchmarks/results/transforms.json

Forward (``forward_grid_batch``) and inverse (``inverse_grid_batch``) transforms of batches of
7 and 1000 mirror-symmetric patches at ``n_max = 12`` on the 64 x 128 hemisphere grid, both ways
of doing the Fourier step over ``lam`` (``dft``, the default, and ``fft``).  Compile time is
reported apart from run time (the median of repeats, ``block_until_ready``).  The float64 max
error is taken against the numpy reference of :mod:`jaxmark.spheroidal.reference` (on a subset
of the batch of 1000).

Side by side, in the same run: ducc0's ``sht.analysis_2d`` / ``synthesis_2d`` (if ducc0 is
importable; ``.venv/bin/pip install ducc0``) with the ``"GL"`` geometry on the full-sphere
``2 n_phi x n_lambda`` grid holding the mirrored values, ``nthreads=2``, one call per patch (ducc0
has no batch axis for spin 0).  ducc0's complex orthonormal ``a_lm`` (Condon-Shortley phase) are
converted to the package's real 4-pi-normalized coefficients to check that both compute the same
thing; the conversion is not timed, nor is building the mirrored maps.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
from _machine import cpu_model

import jaxmark  # noqa: F401  (float64)
from jaxmark.spheroidal import (
    degrees_orders,
    forward_grid_batch,
    inverse_grid_batch,
    make_plan,
    n_coefs,
    symmetric_mask,
)
from jaxmark.spheroidal.reference import forward_grid_ref, inverse_grid_ref

try:
    import ducc0
except ImportError:  # optional benchmark dependency
    ducc0 = None


def _machine_info() -> dict:
    info = {
        "nproc": os.cpu_count(),
        "nproc_affinity": len(os.sched_getaffinity(0))
        if hasattr(os, "sched_getaffinity")
        else None,
        "cpu": cpu_model(),
        "platform": platform.platform(),
        "python": sys.version.split()[0],
        "jax": jax.__version__,
        "jaxlib": jax.lib.__version__ if hasattr(jax.lib, "__version__") else None,
        "numpy": np.__version__,
        "jax_devices": [str(d) for d in jax.devices()],
        "x64": bool(jax.config.jax_enable_x64),
        "ducc0": getattr(ducc0, "__version__", None) if ducc0 is not None else None,
    }
    try:
        import jaxlib

        info["jaxlib"] = jaxlib.__version__
    except Exception:  # noqa: BLE001
        pass
    return info


# --- ducc0 <-> jaxmark coefficient conversion ------------------------------------------------
# Y_nm = (-1)^m (e_nm + i e_n,-m) / sqrt(8 pi) for m > 0 and Y_n0 = e_n0 / sqrt(4 pi), so a real
# U = sum a_n0 Y_n0 + 2 sum_{m>0} Re(a_nm Y_nm) has u_n0 = a_n0 / sqrt(4 pi),
# u_nm = (-1)^m Re(a_nm) / sqrt(2 pi), u_n,-m = -(-1)^m Im(a_nm) / sqrt(2 pi).


def _ducc_index(n_max: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    n, m = degrees_orders(n_max)
    am = np.abs(m)
    idx = am * (2 * n_max + 1 - am) // 2 + n  # healpy ordering
    sign = np.where(am % 2 == 1, -1.0, 1.0)
    return idx, m, sign


def ducc_alm_to_coeffs(alm: np.ndarray, n_max: int) -> np.ndarray:
    idx, m, sign = _ducc_index(n_max)
    a = alm[..., idx]
    out = np.where(m == 0, a.real / math.sqrt(4 * math.pi), 0.0)
    out = np.where(m > 0, sign * a.real / math.sqrt(2 * math.pi), out)
    out = np.where(m < 0, -sign * a.imag / math.sqrt(2 * math.pi), out)
    return out


def coeffs_to_ducc_alm(coeffs: np.ndarray, n_max: int) -> np.ndarray:
    n, m = degrees_orders(n_max)
    size = (n_max + 1) * (n_max + 2) // 2
    alm = np.zeros(coeffs.shape[:-1] + (size,), dtype=np.complex128)
    for f in range(coeffs.shape[-1]):
        nn, mm = int(n[f]), int(m[f])
        if mm < 0:
            continue
        j = mm * (2 * n_max + 1 - mm) // 2 + nn
        if mm == 0:
            alm[..., j] = math.sqrt(4 * math.pi) * coeffs[..., f]
        else:
            g = nn * nn + nn - mm
            s = -1.0 if mm % 2 else 1.0
            alm[..., j] = s * math.sqrt(2 * math.pi) * (coeffs[..., f] - 1j * coeffs[..., g])
    return alm


def prepare_jaxmark(plan, values, coeffs, ref_idx, c_ref, v_ref):
    """Compile both batch transforms; return {op: (callable, info)} with compile time and error."""
    out = {}
    v_dev = jnp.asarray(values)
    c_dev = jnp.asarray(coeffs)
    for name, fn, arg, ref in (
        ("forward", forward_grid_batch, v_dev, c_ref),
        ("inverse", inverse_grid_batch, c_dev, v_ref),
    ):
        t0 = time.perf_counter()
        compiled = fn.lower(plan, arg).compile()
        compile_s = time.perf_counter() - t0
        result = np.asarray(compiled(plan, arg).block_until_ready())  # also the warm-up
        # the public (cached-jit) entry point gives the same numbers
        np.testing.assert_allclose(np.asarray(fn(plan, arg))[ref_idx], result[ref_idx], atol=0)
        info = {
            "compile_s": compile_s,
            "max_abs_err_vs_reference": float(np.max(np.abs(result[ref_idx] - ref))),
        }
        out[name] = (lambda c=compiled, a=arg: c(plan, a).block_until_ready(), info)
    return out


def prepare_ducc(plan, values, coeffs, ref_idx, c_ref, v_ref, nthreads):
    """ducc0 per-patch loops on the mirrored full-sphere GL grid; {op: (callable, info)}."""
    n_max = plan.n_max
    n_phi, n_lambda = plan.grid.n_phi, plan.grid.n_lambda
    # full GL sphere, rows from the north pole down: north = our rows reversed, south = mirror
    full = np.ascontiguousarray(np.concatenate([values[:, ::-1], values], axis=1))[:, None]
    alms = coeffs_to_ducc_alm(coeffs, n_max)[:, None]
    batch = len(values)

    def analysis():
        return [
            ducc0.sht.analysis_2d(map=full[b], spin=0, lmax=n_max, geometry="GL", nthreads=nthreads)
            for b in range(batch)
        ]

    def synthesis():
        return [
            ducc0.sht.synthesis_2d(
                alm=alms[b],
                spin=0,
                lmax=n_max,
                geometry="GL",
                ntheta=2 * n_phi,
                nphi=n_lambda,
                nthreads=nthreads,
            )
            for b in range(batch)
        ]

    c = ducc_alm_to_coeffs(np.stack([r[0] for r in analysis()]), n_max)[ref_idx]
    v = np.stack([r[0, n_phi:] for r in synthesis()])[ref_idx]  # northern half, our row order
    return {
        "forward": (analysis, {"max_abs_err_vs_reference": float(np.max(np.abs(c - c_ref)))}),
        "inverse": (synthesis, {"max_abs_err_vs_reference": float(np.max(np.abs(v - v_ref)))}),
    }


def time_round_robin(contenders: dict, repeats: int, batch: int) -> dict:
    """Time every (contender, op) in turn, ``repeats`` rounds, so all see the same machine load.

    Returns {contender: {op: info + run_s_median, run_s_min, per_patch_us}}.
    """
    times = {(who, op): [] for who, ops in contenders.items() for op in ops}
    for _ in range(repeats):
        for who, ops in contenders.items():
            for op, (fn, _) in ops.items():
                t0 = time.perf_counter()
                fn()
                times[(who, op)].append(time.perf_counter() - t0)
    out = {}
    for who, ops in contenders.items():
        out[who] = {}
        for op, (_, info) in ops.items():
            ts = times[(who, op)]
            med = statistics.median(ts)
            out[who][op] = dict(
                info, run_s_median=med, run_s_min=min(ts), per_patch_us=med / batch * 1e6
            )
    return out


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/transforms.json"))
    parser.add_argument("--n-max", type=int, default=12)
    parser.add_argument("--n-phi", type=int, default=64)
    parser.add_argument("--n-lambda", type=int, default=128)
    parser.add_argument("--batches", type=int, nargs="+", default=[7, 1000])
    parser.add_argument("--ref-subset", type=int, default=8, help="patches checked vs numpy")
    parser.add_argument("--nthreads", type=int, default=2, help="ducc0 threads")
    parser.add_argument("--quick", action="store_true", help="few repeats (smoke test)")
    args = parser.parse_args(argv)

    n_max = args.n_max
    plans = {
        m: make_plan(n_max, args.n_phi, args.n_lambda, lam_transform=m) for m in ("dft", "fft")
    }
    grid = plans["dft"].grid
    rng = np.random.default_rng(2026)
    report = {
        "benchmark": "jaxmark.spheroidal grid transforms vs ducc0.sht",
        "n_max": n_max,
        "grid": [args.n_phi, args.n_lambda],
        "ducc0_grid": [2 * args.n_phi, args.n_lambda],
        "ducc0_nthreads": args.nthreads,
        "machine": _machine_info(),
        "loadavg_before": os.getloadavg() if hasattr(os, "getloadavg") else None,
        "timing": "median of repeats, contenders interleaved round-robin, block_until_ready",
        "results": [],
    }
    mask = symmetric_mask(n_max)
    for batch in args.batches:
        values = rng.normal(size=(batch, args.n_phi, args.n_lambda))
        coeffs = rng.normal(size=(batch, n_coefs(n_max))) * mask
        ref_idx = np.unique(np.linspace(0, batch - 1, min(batch, args.ref_subset)).astype(int))
        c_ref = np.stack([forward_grid_ref(grid, values[i], n_max) for i in ref_idx])
        v_ref = np.stack([inverse_grid_ref(grid, coeffs[i], n_max) for i in ref_idx])
        repeats = 3 if args.quick else (50 if batch <= 100 else 15)
        entry = {"batch": batch, "repeats": repeats, "reference_subset": ref_idx.tolist()}
        contenders = {
            f"jaxmark_{method}": prepare_jaxmark(plan, values, coeffs, ref_idx, c_ref, v_ref)
            for method, plan in plans.items()
        }
        if ducc0 is not None:
            contenders["ducc0"] = prepare_ducc(
                plans["dft"], values, coeffs, ref_idx, c_ref, v_ref, args.nthreads
            )
        entry.update(time_round_robin(contenders, repeats, batch))
        if ducc0 is not None:
            for method in plans:
                entry[f"ratio_jaxmark_{method}_over_ducc0"] = {
                    k: entry[f"jaxmark_{method}"][k]["run_s_median"]
                    / entry["ducc0"][k]["run_s_median"]
                    for k in ("forward", "inverse")
                }
        else:
            entry["ducc0"] = None
            entry["ducc0_note"] = "ducc0 not importable: pip install ducc0 to compare"
        entry["loadavg_after"] = os.getloadavg() if hasattr(os, "getloadavg") else None
        report["results"].append(entry)
        _print_entry(entry)

    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(report, indent=2) + "\n")
    print(f"wrote {args.out}")
    return report


def _print_entry(entry) -> None:
    batch = entry["batch"]
    for who in ("jaxmark_dft", "jaxmark_fft", "ducc0"):
        r = entry.get(who)
        if not r:
            continue
        for k in ("forward", "inverse"):
            x = r[k]
            comp = f" compile {x['compile_s'] * 1e3:7.1f} ms" if "compile_s" in x else " " * 19
            print(
                f"B={batch:5d} {who:12s} {k:8s} run {x['run_s_median'] * 1e3:9.3f} ms"
                f"{comp}  err {x['max_abs_err_vs_reference']:.1e}"
            )
    for method in ("dft", "fft"):
        ratio = entry.get(f"ratio_jaxmark_{method}_over_ducc0")
        if ratio:
            print(
                f"B={batch:5d} ratio jaxmark_{method}/ducc0: forward {ratio['forward']:.2f}, "
                f"inverse {ratio['inverse']:.2f}"
            )


if __name__ == "__main__":
    main()
