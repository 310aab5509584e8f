"""The zoo's tube and coarse sphere, 10 keys, low band only (Params(high_band=False)):
MRMS, iterations, D_L (the high band's share of the distortion on coarse meshes)."""
import sys, json
sys.path.insert(0, "/work/main/benchmarks")
import numpy as np, jaxmark
from bench_surface import load
for name in sys.argv[1].split(","):
    v, f = load(name); mesh = jaxmark.Mesh(vertices=v, faces=f)
    p = jaxmark.Params(analysis="surface", high_band=False)
    for key in range(10):
        mk, tr = jaxmark.embed(mesh, f"bench key {key}", p, return_trace=True)
        d = jaxmark.detect(mk, f"bench key {key}", p)
        print(json.dumps(dict(mesh=name, key=key, high_band=False, it=len(tr.d_low)-1, mrms=float(jaxmark.metrics.mrms(v, f, np.asarray(mk.vertices), f)), d_low=float(d.d_low), d_high=float(d.d_high))), flush=True)
