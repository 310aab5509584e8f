import sys, numpy as np, jaxmark, json
from jaxmark.attacks import find_attack
from jaxmark.metrics import mrms
mesh, key, u0, ratio = sys.argv[1], sys.argv[2], float(sys.argv[3]), float(sys.argv[4])
m = jaxmark.load_mesh(f"/work/shared/meshes/{mesh}")
p = jaxmark.Params(analysis="surface", strength=0.01, lattice_floor=u0, high_band=False, surface_fold_ratio=ratio)
w, tr = jaxmark.embed(m, key, p, return_trace=True)
out = dict(mesh=mesh, key=key, ratio=ratio, iters=len(tr.d_low)-1, mrms=mrms(m.vertices, m.faces, w.vertices, w.faces))
fn, kw = find_attack("uniform_noise")
r = []
for seed in (1, 2):
    xv, _ = fn(np.array(w.vertices), w.faces, percent=0.3, seed=seed)
    d = jaxmark.detect(w.with_vertices(xv), key, p)
    r.append((round(d.d_low, 3), round(d.log10_pfa_low, 1)))
out["B"] = r
print(json.dumps(out), flush=True)
