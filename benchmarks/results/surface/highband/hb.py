import sys, json
sys.path.insert(0, "/work/main/benchmarks")
import numpy as np, jaxmark
from bench_surface import load
name = sys.argv[1]
v, f = load(name); mesh = jaxmark.Mesh(vertices=v, faces=f)
for key in sys.argv[2].split(","):
    for hb in (True, False):
        p = jaxmark.Params(analysis="surface", high_band=hb)
        mk, tr = jaxmark.embed(mesh, f"bench key {key}", p, return_trace=True)
        d = jaxmark.detect(mk, f"bench key {key}", p)
        print(json.dumps(dict(mesh=name, key=key, high_band=hb, it=len(tr.d_low)-1, mrms=float(jaxmark.metrics.mrms(v, f, np.asarray(mk.vertices), f)), d_low=float(d.d_low), d_high=float(d.d_high))), flush=True)
