"""Benchmark: batch blind detection of many watermark keys (the paper's H0 protocol).

Sec. V of Konstantinides et al. (2009) builds each ROC from 1000 patch groups
with at least 1000 keys per group. This times
:func:`jaxmark.scheme.statistics.batch_detection_ratio` for B = 10^6 random
watermark sequences (generated inside the jitted computation by
:func:`~jaxmark.scheme.statistics.random_watermarks`) against K = 7 patches at
N_L = 5, N_H = 12 (eqs 55-62), with random coefficients of realistic size
(|u_nm| ~ 0.1 / (1 + n)^1.5), t_min = 0.005, c = 0.01.

Reported: compile time (ahead of time, ``jit(...).lower(...).compile()``),
the median and minimum wall time of several runs and their process CPU time
(the machine may be shared: see ``load_average``), the maximum error against a plain numpy reference
(eqs 55-60 literally, cell index found by walking the edges of eq. 42) on a
subset of the sequences, and machine information.

    .venv/bin/python benchmarks/bench_detection.py --out benchmarks/results/detection.json
"""

from __future__ import annotations

import argparse
import inspect
import json
import os
import platform
import statistics as pystats
import sys
import time

import numpy as np
from _machine import cpu_model


def ref_quantize(z, c, t_min):
    """Eq. 46, the cell index found by walking up the edges d^j of eq. 42."""
    z = np.asarray(z, float)
    a = np.abs(z)
    L = np.log1p(c) - np.log1p(-c)
    j = np.where(a >= t_min, 1, 0)
    while True:
        step = (j >= 1) & (a >= t_min * np.exp(j * L))
        if not step.any():
            break
        j = j + step
    return np.where(j >= 1, np.sign(z) * t_min * np.exp(j * L) * (1 - c), z)


def ref_detection(u, w, c, t_min, low, high):
    """D_L, D_H of eqs 55-62 for one sequence, numpy, vectorised over coefficients."""
    s = 1 - c * w
    x = u * s
    inl = np.abs(x) >= t_min
    qu = ref_quantize(x, c, t_min) / s
    z = u - qu
    with np.errstate(divide="ignore", invalid="ignore"):
        v = 1 - np.abs(z * (1 - c)) / np.abs(qu * c)
    out = []
    for band in (low, high):
        sel = inl & band
        a = np.abs(u[sel])
        out.append(np.sum(a * v[sel]) / np.sum(a) if sel.any() else np.nan)
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", default="benchmarks/results/detection.json")
    p.add_argument("--n-sequences", type=int, default=1_000_000)
    p.add_argument("--block-size", type=int, default=None, help="default: the library's")
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--n-check", type=int, default=200, help="sequences checked vs numpy")
    p.add_argument("--seed", type=int, default=2009)
    args = p.parse_args(argv)

    t_import = time.perf_counter()
    import jax

    import jaxmark
    from jaxmark.scheme import keys, statistics

    t_import = time.perf_counter() - t_import

    K, n_max, n_low, n_high, t_min, c = 7, 12, 5, 12, 0.005, 0.01
    B = args.n_sequences
    rng = np.random.default_rng(args.seed)
    deg, _ = keys.degree_order(n_max)
    u = rng.normal(size=(K, (n_max + 1) ** 2)) * 0.1 / (1.0 + deg) ** 1.5
    rw = statistics.random_watermarks(jax.random.key(args.seed), B, K, n_max)
    kw = {} if args.block_size is None else {"block_size": args.block_size}

    def batch(coeffs, seqs):
        return statistics.batch_detection_ratio(coeffs, seqs, c, t_min, n_low, n_high, **kw)

    t0 = time.perf_counter()
    compiled = jax.jit(batch).lower(u, rw).compile()  # ahead of time: compile alone
    compile_s = time.perf_counter() - t0

    def run():
        out = compiled(u, rw)
        jax.block_until_ready(out)
        return out

    t0 = time.perf_counter()
    d_low, d_high = run()
    first = time.perf_counter() - t0
    times, cpu = [], []
    for _ in range(args.repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        run()
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    median = pystats.median(times)

    # accuracy on a subset: numpy reference and the jaxmark per-sequence path
    d_low, d_high = np.asarray(d_low), np.asarray(d_high)
    idx = np.unique(np.linspace(0, B - 1, min(args.n_check, B)).astype(int))
    low, high = statistics.band_masks(n_max, n_low, n_high)
    err_ref = 0.0
    err_jax = 0.0
    for b in idx:
        w = np.asarray(rw.materialize(int(b), int(b) + 1)[0])
        rl, rh = ref_detection(u, w, c, t_min, low, high)
        st = statistics.detection_ratio(u, w, c, t_min, n_low, n_high)
        err_ref = max(err_ref, abs(d_low[b] - rl), abs(d_high[b] - rh))
        err_jax = max(err_jax, abs(d_low[b] - float(st.d_low)), abs(d_high[b] - float(st.d_high)))
    st0 = statistics.detection_ratio(u, np.asarray(rw.materialize(0, 1)[0]), c, t_min, 5, 12)

    result = {
        "benchmark": "batch_detection_ratio with on-the-fly random_watermarks",
        "command": " ".join([os.path.relpath(sys.executable), *sys.argv]),
        "params": {
            "n_sequences": B,
            "n_patches": K,
            "n_max": n_max,
            "n_low": n_low,
            "n_high": n_high,
            "t_min": t_min,
            "c": c,
            "block_size": args.block_size
            or inspect.signature(statistics.batch_detection_ratio).parameters["block_size"].default,
            "coefficients": f"N(0,1) * 0.1 / (1+n)^1.5, seed {args.seed}",
            "band_entries_per_sequence": int(K * (low.sum() + high.sum())),
            "candidate_entries_per_sequence": int(
                np.sum((np.abs(u) * (1 + c) >= t_min) & (low | high))
            ),
            "s_f_size_low_high": [int(st0.n_low_used), int(st0.n_high_used)],
        },
        "compile_s": compile_s,
        "first_run_s": first,
        "run_median_s": median,
        "run_min_s": min(times),
        "runs_s": times,
        "run_cpu_median_s": pystats.median(cpu),
        "runs_cpu_s": cpu,
        "sequences_per_s": B / median,
        "max_abs_err_vs_numpy_reference": err_ref,
        "max_abs_err_vs_detection_ratio": err_jax,
        "n_checked": int(idx.size),
        "h0_check": {
            "mean_d_low": float(np.mean(d_low)),
            "std_d_low": float(np.std(d_low)),
            "sigma_low_formula": float(st0.sigma_low),
            "mean_d_high": float(np.mean(d_high)),
            "std_d_high": float(np.std(d_high)),
            "sigma_high_formula": float(st0.sigma_high),
        },
        "machine": {
            "nproc": os.cpu_count(),
            "sched_affinity": len(os.sched_getaffinity(0))
            if hasattr(os, "sched_getaffinity")
            else None,
            "cpu": cpu_model(),
            "platform": platform.platform(),
            "python": platform.python_version(),
            "jax": jax.__version__,
            "jaxlib": getattr(jax.lib, "__version__", None) or jax.__version__,
            "jaxmark": jaxmark.__version__,
            "devices": [str(d) for d in jax.devices()],
            "xla_flags": os.environ.get("XLA_FLAGS", ""),
            "load_average": list(os.getloadavg()) if hasattr(os, "getloadavg") else None,
        },
        "import_s": t_import,
    }
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    with open(args.out, "w") as f:
        json.dump(result, f, indent=2)
    print(
        f"B={B}: compile {compile_s:.2f} s, run median {median:.3f} s "
        f"(min {min(times):.3f} s, CPU {pystats.median(cpu):.3f} s), {B / median:.3g} seq/s; "
        f"max err vs numpy {err_ref:.2e}, "
        f"vs detection_ratio {err_jax:.2e}; nproc={os.cpu_count()}, jax {jax.__version__}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
