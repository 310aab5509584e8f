import sys, numpy as np, jaxmark
from jaxmark.mesh.zoo import zoo_mesh
from jaxmark.metrics import mrms
p = jaxmark.Params(analysis="surface")
for z in ("torus", "tube", "components", "coarse"):
    v, f = zoo_mesh(z); m = jaxmark.Mesh(v, f)
    w, tr = jaxmark.embed(m, "cmp key", p, return_trace=True)
    print(z, len(tr.d_low), ["%.12f" % d for d in tr.d_low], "%.6e" % mrms(v, f, np.asarray(w.vertices), f))
