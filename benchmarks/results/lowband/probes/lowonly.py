"""python lowonly.py MESH KEY C U0 low|all [smoothed|surface], PX='{"n_patches": 5}' optional:
one real embedding with Params(high_band=(mode != "low")): MRMS, D_L, D_H, and (D_L, log10
Pfa) under the paper's uniform noise 0.3% and 0.7%, seeds 1-3 (one JSON line)."""
import sys, os, numpy as np, jaxmark, json
from jaxmark.attacks import find_attack
from jaxmark.metrics import mrms
mesh_name, key, c, u0, mode = sys.argv[1], sys.argv[2], float(sys.argv[3]), float(sys.argv[4]), sys.argv[5]
m = jaxmark.load_mesh(f"/work/shared/meshes/{mesh_name}")
p = jaxmark.Params(analysis=sys.argv[6] if len(sys.argv) > 6 else "surface", strength=c, lattice_floor=u0, high_band=(mode != "low"), **json.loads(os.environ.get("PX", "{}")))
w, tr = jaxmark.embed(m, key, p, return_trace=True)
d0 = jaxmark.detect(w, key, p)
out = dict(px=os.environ.get("PX", ""), mode=mode, c=c, u0=u0, n_low=d0.n_low, iters=len(tr.d_low)-1, mrms=float(mrms(m.vertices, m.faces, w.vertices, w.faces)), D_L=round(d0.d_low,4), D_H=round(d0.d_high,4))
fn, kw = find_attack("uniform_noise")
for lev in (0.3, 0.7):
    r = []
    for seed in (1, 2, 3):
        xv, _ = fn(np.array(w.vertices), w.faces, percent=lev, seed=seed)
        d = jaxmark.detect(w.with_vertices(xv), key, p)
        r.append((round(d.d_low, 3), round(d.log10_pfa_low, 1)))
    out[str(lev)] = r
print(json.dumps(out), flush=True)
