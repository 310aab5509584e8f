"""The face quadrature of the patches (Section IV.C): the embedder's B path against
the detector's reduced path, on a shared mesh.

    python benchmarks/bench_quadrature.py [--mesh bunny.obj] [--key "bench key 1"] \
        [--repeats 5] [--out benchmarks/results/quadrature.json]

For the key's accepted patches on the unmarked mesh: the time to assemble every
patch's B (:func:`patch_map`, the embedder's first analysis) and to compute the
coefficients without it (:func:`patch_coefficients`, every detection and every
later closed-loop iterate), each as the compile time of its kernel (ahead of
time, without the persistent cache) apart from the median run time of ``--repeats``;
and the float64 error of the reduced coefficients against B @ u and of B
against the plain per-point reference (:func:`patch_map_reference`, first patch).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("JAXMARK_CACHE_DIR", "off")  # compile time measured, not loaded

import jaxmark  # noqa: E402
from jaxmark.scheme.analysis import Analyzer  # noqa: E402
from jaxmark.scheme.keys import key_streams  # noqa: E402
from jaxmark.scheme.sampling import (  # noqa: E402
    COEF_CHUNK,
    FACE_CHUNK,
    corner_moments,
    face_points,
    factor_tables,
    patch_coefficients,
    patch_map,
    patch_map_reference,
    point_moments,
)

SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "meshes"


def _timed(fn, repeats):
    t = time.perf_counter()
    first = fn()
    first_s = time.perf_counter() - t
    runs = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        runs.append(time.perf_counter() - t)
    return first, first_s, statistics.median(runs), runs


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mesh", default="bunny.obj")
    ap.add_argument("--key", default="bench key 1")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--out", default="benchmarks/results/quadrature.json")
    ap.add_argument("--shared", default=str(SHARED), help="folder of the reference meshes")
    args = ap.parse_args()
    m = jaxmark.load_mesh(Path(args.shared) / args.mesh)
    p = jaxmark.Params()
    import jax.numpy as jnp

    coef_t, trig_t = (jnp.asarray(t) for t in factor_tables(p.n_high))
    t = time.perf_counter()
    # The reduced path's two kernels: the rule points, then their moments.
    face_points.lower(
        jnp.zeros((COEF_CHUNK, 3, 2)), jnp.zeros((COEF_CHUNK, 3)), 0.5, float(p.taper)
    ).compile()
    n_points = 7 * COEF_CHUNK
    point_moments.lower(
        *[jnp.zeros(n_points)] * 5, coef_t, trig_t, p.n_high
    ).compile()  # fmt: skip
    compile_reduced = time.perf_counter() - t
    t = time.perf_counter()
    corner_moments.lower(jnp.zeros((FACE_CHUNK, 3, 2)), 0.5, p.n_high, float(p.taper)).compile()
    compile_b = time.perf_counter() - t
    an = Analyzer(m.n_vertices, np.asarray(m.faces), p)
    x = np.array(m.vertices[an.vertices])
    a = an.analyze(x, key_streams(args.key), with_maps=False)
    faces, lift = an.fill.faces, an.fill.lift
    u = a.jacobi[2]
    u_filled = lift @ u

    def with_b():
        return [patch_map(c, faces, lift, p.n_high, p.taper) for c in a.charts]

    def reduced():
        return [patch_coefficients(c, faces, u_filled, p.n_high, p.taper) for c in a.charts]

    coef, red_first, red_med, red_runs = _timed(reduced, args.repeats)
    maps, b_first, b_med, b_runs = _timed(with_b, args.repeats)
    via_b = [pm.matrix @ u[pm.columns] for pm in maps]
    err_coef = max(
        float(np.abs(c - v).max() / np.abs(v).max()) for c, v in zip(coef, via_b, strict=True)
    )
    ref = patch_map_reference(a.charts[0], faces, lift, p.n_high, p.taper)
    err_b = float(np.abs(ref.matrix - maps[0].matrix).max() / np.abs(ref.matrix).max())
    res = {
        "mesh": args.mesh,
        "key": args.key,
        "n_patches": len(a.charts),
        "faces_per_patch": [int(len(c.faces)) for c in a.charts],
        "reduced": {
            "compile_s": compile_reduced,
            "first_call_s": red_first,
            "median_s": red_med,
            "runs_s": red_runs,
        },
        "with_b": {
            "compile_s": compile_b,
            "first_call_s": b_first,
            "median_s": b_med,
            "runs_s": b_runs,
        },
        "speedup": b_med / red_med,
        "max_rel_error_reduced_vs_b_at_u": err_coef,
        "max_rel_error_b_vs_reference_patch0": err_b,
        "machine": {
            "nproc": os.cpu_count(),
            "platform": platform.platform(),
            "load_average": os.getloadavg(),
        },
    }
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(res, indent=1))
    print(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
