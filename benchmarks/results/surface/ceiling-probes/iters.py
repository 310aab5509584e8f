import sys, numpy as np, jaxmark
from jaxmark import metrics
from jaxmark.mesh.zoo import zoo_mesh
from jaxmark.scheme.watermark import analyzer_for, _streams
from jaxmark.scheme.embedder import closed_loop
name, key = sys.argv[1], sys.argv[2]
v, f = zoo_mesh(name)
for n in (1, 2, 3, 12):
    p = jaxmark.Params(analysis="surface", max_iterations=n, anderson_memory=0, pfa=0.5)
    an = analyzer_for(len(v), f, p)
    x0 = np.array(v[an.vertices])
    x, tr = closed_loop(an, x0, _streams(f"bench key {key}"))
    mv = np.array(v); mv[an.vertices] = x
    print(name, key, "max_it", n, "DL", np.round(tr.d_low, 4)[-1], f"mrms {metrics.mrms(v, f, mv, f):.2e}", flush=True)
