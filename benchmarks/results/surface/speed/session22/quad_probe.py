import time, numpy as np, jax, jaxmark
from jaxmark.scheme.surface import quadrature as Q
from jaxmark.scheme.surface import analysis as A
import jaxmark.scheme.surface.analysis as SA
name="igea"; m = jaxmark.load_mesh(f"/work/shared/meshes/{name}.ply")
p = jaxmark.Params(analysis="surface")
rec = []
orig = Q.patch_coefficients
def wrapped(xs_all, frame, n_max, width):
    t=time.perf_counter()
    sub = Q.refine(xs_all, frame, width)[0]
    t1=time.perf_counter()
    out = orig(xs_all, frame, n_max, width)
    rec.append((len(xs_all), len(sub), t1-t, time.perf_counter()-t))
    return out
SA.patch_coefficients = wrapped
jaxmark.detect(m, "bench key 0", p)
rec.clear()
t=time.perf_counter(); jaxmark.detect(m, "bench key 0", p); print("detect", time.perf_counter()-t)
for r in rec: print(r)
