"""Embeddings with the derivative maps on the coefficients' quadrature (default) and on a
coarser one (the taper band not refined): iterations, time, MRMS, D_L."""
import sys, time, json, os
sys.path.insert(0, "/work/main/benchmarks")
import numpy as np, jaxmark
from bench_surface import load
from jaxmark.scheme.surface import quadrature as Q, analysis as A
from jaxmark.metrics import mrms
orig = A.patch_derivatives
mode = sys.argv[1]
level = int(sys.argv[2]) if len(sys.argv) > 2 else 0
def pd(*a, **k):
    old = Q.TAPER_LEVEL, Q.MAX_LEVEL; Q.TAPER_LEVEL = level
    if mode == "none": Q.MAX_LEVEL = 0
    try: return orig(*a, **k)
    finally: Q.TAPER_LEVEL, Q.MAX_LEVEL = old
if mode in ("coarse", "none"): A.patch_derivatives = pd
p = jaxmark.Params(analysis="surface")
for name in sys.argv[3].split(","):
    v, f = load(name); mesh = jaxmark.Mesh(vertices=v, faces=f)
    jaxmark.embed(mesh, "warm", p)
    for key in ["bench key 0", "bench key 1", "bench key 2"]:
        t = time.perf_counter()
        try:
            mk, tr = jaxmark.embed(mesh, key, p, return_trace=True)
        except Exception as e:
            print(json.dumps(dict(mode=mode, mesh=name, key=key, error=str(e)[:100]))); continue
        dt = time.perf_counter() - t
        d = jaxmark.detect(mk, key, p)
        print(json.dumps(dict(mode=mode, level=level, mesh=name, key=key, embed_s=round(dt, 2), it=len(tr.d_low) - 1,
              mrms=float(mrms(v, f, np.asarray(mk.vertices), f)), d_low=float(d.d_low), load=os.getloadavg()[0])), flush=True)
