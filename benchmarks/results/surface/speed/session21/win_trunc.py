"""Embeddings with the window Jacobian over the window's faces (default) or only those
within R s of the patch centre; both with the jet's taper band unrefined."""
import sys, time, json, os
sys.path.insert(0, "/work/main/benchmarks")
import numpy as np, jaxmark
from bench_surface import load
from jaxmark.scheme.surface import quadrature as Q, analysis as A, layout as L
from jaxmark.metrics import mrms
orig = A.patch_derivatives
def pd(*a, **k):
    old = Q.TAPER_LEVEL; Q.TAPER_LEVEL = 0
    try: return orig(*a, **k)
    finally: Q.TAPER_LEVEL = old
A.patch_derivatives = pd
R = float(sys.argv[1])
if R > 0:
    orig_pm = A.SurfaceAnalyzer._patch_map
    def pm(self, y, dirs, q):
        fr = q.frame; near, win, fi, fc = fr.support
        cen = y[self.faces[win]].mean(axis=1)
        s = L.WINDOW * fr.radius
        keep = win[np.sum((cen - fr.centre) ** 2, axis=1) <= (R * s) ** 2]
        q = q._replace(frame=fr._replace(support=(near, keep, fi, fc)))
        return orig_pm(self, y, dirs, q)
    A.SurfaceAnalyzer._patch_map = pm
p = jaxmark.Params(analysis="surface")
for name in sys.argv[2].split(","):
    v, f = load(name); mesh = jaxmark.Mesh(vertices=v, faces=f)
    jaxmark.embed(mesh, "warm", p)
    for key in ["bench key 0", "bench key 1", "bench key 2"]:
        t = time.perf_counter()
        try:
            mk, tr = jaxmark.embed(mesh, key, p, return_trace=True)
        except Exception as e:
            print(json.dumps(dict(R=R, mesh=name, key=key, error=str(e)[:100]))); continue
        dt = time.perf_counter() - t
        d = jaxmark.detect(mk, key, p)
        print(json.dumps(dict(R=R, mesh=name, key=key, embed_s=round(dt, 2), it=len(tr.d_low) - 1,
              mrms=float(mrms(v, f, np.asarray(mk.vertices), f)), d_low=float(d.d_low), load=os.getloadavg()[0])), flush=True)
