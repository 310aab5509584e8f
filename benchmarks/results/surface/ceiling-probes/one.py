import sys, json, numpy as np, jaxmark
from jaxmark import metrics
from jaxmark.mesh.zoo import zoo_mesh
name, key = sys.argv[1], sys.argv[2]
kw = json.loads(sys.argv[3]) if len(sys.argv) > 3 else {}
kw.setdefault("analysis", "surface")
if name.endswith((".obj", ".ply")):
    m0 = jaxmark.load_mesh(name); v, f = np.asarray(m0.vertices), np.asarray(m0.faces)
else:
    v, f = zoo_mesh(name)
p = jaxmark.Params(**kw)
m = jaxmark.Mesh(vertices=v, faces=f)
try:
    mk, tr = jaxmark.embed(m, f"bench key {key}", p, return_trace=True)
except ValueError as e:
    print(name[-12:], key, kw, "FAILED", e); sys.exit()
d = jaxmark.detect(mk, f"bench key {key}", p)
w = [jaxmark.detect(mk, f"bench key {key}-wrong-{i}", p) for i in range(5)]
print(name[-12:], key, kw, f"mrms {metrics.mrms(v,f,np.asarray(mk.vertices),f):.2e} it {len(tr.d_low)-1} DL {d.d_low:.4f} lp {d.log10_pfa_low:.0f} n {d.n_patches} wrong {np.round([x.d_low for x in w],3)} wrong lp {np.round([x.log10_pfa_low for x in w],1)}", flush=True)
