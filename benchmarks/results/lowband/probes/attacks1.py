"""python attacks1.py MESH KEY C U0 (env PX: more Params fields as JSON): one embedding
(surface analysis, low band only) and D_L (log10 Pfa) after Table I's B, C, E, G, I and
K (seed 1), one JSON line (session 16)."""
import sys, os, json, numpy as np, jaxmark
from jaxmark.attacks.combined import paper_attacks
from jaxmark.metrics import mrms
mesh_name, key, c, u0 = sys.argv[1], sys.argv[2], float(sys.argv[3]), float(sys.argv[4])
m = jaxmark.load_mesh(f"/work/shared/meshes/{mesh_name}")
p = jaxmark.Params(analysis="surface", strength=c, lattice_floor=u0, high_band=False, **json.loads(os.environ.get("PX", "{}")))
w, tr = jaxmark.embed(m, key, p, return_trace=True)
out = dict(mesh=mesh_name, key=key, iters=len(tr.d_low) - 1, mrms=float(mrms(m.vertices, m.faces, w.vertices, w.faces)))
atk = paper_attacks()
for name in ("B_noise_0.3", "C_noise_0.7", "E_taubin_2", "G_taubin_12", "I_simplification_0.6", "K_H+E"):
    fn, kw = atk[name]
    v, f = fn(np.asarray(w.vertices), np.asarray(w.faces), **kw, seed=1)
    d = jaxmark.detect(jaxmark.Mesh(vertices=v, faces=f), key, p)
    out[name[0]] = (round(d.d_low, 3), round(d.log10_pfa_low, 1), d.n_patches)
print(json.dumps(out), flush=True)
