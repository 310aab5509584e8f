"""Session 17: bunny detections (surface analysis, warm) with the window kernel before and
after 3e4b7aa, interleaved in one process (the old kernel swapped in from win_bench.py).

    python benchmarks/results/surface/speed/session17/detect_pair.py
"""
import importlib.util
import os
import time
from pathlib import Path

import numpy as np

import jaxmark
from jaxmark.scheme.surface import window as W

here = Path(__file__).resolve().parent
shared = here.parents[5] / "shared" / "meshes"
spec = importlib.util.spec_from_file_location("wb", here / "win_bench.py")
m = jaxmark.load_mesh(shared / "bunny.obj")
p = jaxmark.Params(analysis="surface")
after = W._window_steps
# the old kernel, defined in win_bench.py as `before` (it also runs its own timing first)
wb = importlib.util.module_from_spec(spec)
spec.loader.exec_module(wb)
kernels = {"before": wb.before, "after": after}
for name, k in kernels.items():  # warm both
    W._window_steps = k
    jaxmark.detect(m, "bench key 0", p)
out = {"before": [], "after": []}
for rep in range(3):
    for name, k in kernels.items():
        W._window_steps = k
        for key in range(3):
            t = time.perf_counter()
            d = jaxmark.detect(m, f"bench key {key}", p)
            out[name].append(time.perf_counter() - t)
print("load", os.getloadavg())
for name, ts in out.items():
    print(name, "median", round(float(np.median(ts)), 3), "s; each", np.round(ts, 3).tolist())
