"""python benchmarks/results/surface/lattice-floor/real.py MESH KEY C U0 [ANALYSIS]

One real embedding with Params(strength=C, lattice_floor=U0): iterations, MRMS, D_L, a
wrong key, the unmarked mesh, and two seeds each of the presets B, C, E, H (one JSON line)."""
import sys, time, json, numpy as np, jaxmark
from jaxmark.attacks import find_attack
from jaxmark.metrics import mrms
mesh_name, key, c, floor = sys.argv[1], sys.argv[2], float(sys.argv[3]), float(sys.argv[4])
analysis = sys.argv[5] if len(sys.argv) > 5 else "surface"
m = jaxmark.load_mesh(mesh_name if "/" in mesh_name else f"/work/shared/meshes/{mesh_name}")
p = jaxmark.Params(analysis=analysis, strength=c, lattice_floor=floor)
t = time.perf_counter()
w, tr = jaxmark.embed(m, key, p, return_trace=True)
te = time.perf_counter() - t
d0 = jaxmark.detect(w, key, p)
out = {"mesh": mesh_name, "key": key, "analysis": analysis, "c": c, "floor": floor, "iters": len(tr.d_low) - 1,
       "embed_s": round(te, 1), "mrms": mrms(m.vertices, m.faces, w.vertices, w.faces), "D_L": d0.d_low, "lp": d0.log10_pfa_low, "n_low": d0.n_low}
wrong = jaxmark.detect(w, key + " wrong", p)
out["wrong"] = (round(wrong.d_low, 3), round(wrong.log10_pfa_low, 2))
orig = jaxmark.detect(m, key, p)
out["orig"] = (round(orig.d_low, 3), round(orig.log10_pfa_low, 2))
for name in ("B_noise_0.3", "C_noise_0.7", "E_taubin_2", "H_simplification_0.2"):
    fn, kw = find_attack(name)
    for seed in (1, 2):
        v, f = fn(np.array(w.vertices), np.array(w.faces), seed=seed, **kw)
        d = jaxmark.detect(w.with_vertices(v) if len(f) == len(w.faces) and (f == w.faces).all() else jaxmark.Mesh(v, f), key, p)
        out[f"{name[:1]}-{seed}"] = (round(d.d_low, 3), round(d.log10_pfa_low, 2))
print(json.dumps(out), flush=True)
