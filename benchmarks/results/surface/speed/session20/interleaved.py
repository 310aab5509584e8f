"""Warm embed (best of 2 after a first) and detect (median of 5) on the fandisk and the bunny,
surface analysis, "bench key 0"; one JSON line. Run once per code tree, interleaved:
    PYTHONPATH=TREE python benchmarks/results/surface/speed/session20/interleaved.py
"""
import json, os, sys, time
import numpy as np
import jaxmark
from jaxmark import metrics
out = {"tree": os.environ.get("PYTHONPATH", "")}
p = jaxmark.Params(analysis="surface")
for name in ["fandisk", "bunny"]:
    m = jaxmark.load_mesh(f"/work/shared/meshes/{name}.obj")
    key = "bench key 0"
    marked = jaxmark.embed(m, key, p)  # warm-up (compiles)
    ts = []
    for _ in range(2):
        t = time.perf_counter(); marked = jaxmark.embed(m, key, p); ts.append(time.perf_counter() - t)
    out[name + "_embed"] = min(ts)
    ds = []
    for _ in range(5):
        t = time.perf_counter(); d = jaxmark.detect(marked, key, p); ds.append(time.perf_counter() - t)
    out[name + "_detect"] = float(np.median(ds))
    out[name + "_dl"] = float(d.d_low)
    out[name + "_mrms"] = float(metrics.mrms(np.asarray(m.vertices), np.asarray(m.faces), np.asarray(marked.vertices), np.asarray(m.faces)))
out["load"] = os.getloadavg()[0]
print(json.dumps(out), flush=True)
