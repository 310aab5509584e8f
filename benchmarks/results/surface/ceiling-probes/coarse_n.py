import sys, numpy as np, jaxmark
from jaxmark import metrics
from jaxmark.mesh.zoo import zoo_mesh
n = int(sys.argv[1])
v, f = zoo_mesh("coarse", n=n)
p = jaxmark.Params(analysis="surface")
for key in sys.argv[2:]:
    m = jaxmark.Mesh(vertices=v, faces=f)
    mk, tr = jaxmark.embed(m, f"bench key {key}", p, return_trace=True)
    d = jaxmark.detect(mk, f"bench key {key}", p)
    print(n, key, len(v), f"mrms {metrics.mrms(v,f,np.asarray(mk.vertices),f):.2e} it {len(tr.d_low)-1} DL {d.d_low:.4f}", flush=True)
