"""Which layout decision flips candidate 6 of the bunny under noise (surface analysis)."""
import sys, numpy as np, jaxmark
import jaxmark.scheme.surface.analysis as SA
from jaxmark.scheme.watermark import analyzer_for, _streams
from jaxmark.attacks import find_attack
mesh_name, key, c, u0 = sys.argv[1], sys.argv[2], float(sys.argv[3]), float(sys.argv[4])
m = jaxmark.load_mesh(f"/work/shared/meshes/{mesh_name}")
p = jaxmark.Params(analysis="surface", strength=c, lattice_floor=u0, high_band=False)
st = _streams(key)
w = jaxmark.embed(m, st, p)
log = []
pf0, pa0 = SA.place_frame, SA.patch_faces
def pf(surface, point, d, ref, r, mc, hits, ct, steps):
    out = pf0(surface, point, d, ref, r, mc, hits, ct, steps)
    log.append(("frame", tuple(np.round(point, 4)), round(r, 4), out if isinstance(out, str) else "ok"))
    return out
def pa(surface, fr, ratio):
    faces, share = pa0(surface, fr, ratio)
    log.append(("faces", round(fr.radius, 4), None if faces is None else len(faces), share))
    return faces, share
SA.place_frame, SA.patch_faces = pf, pa
an = analyzer_for(w.n_vertices, w.faces, p)
def run(x):
    log.clear(); a = an.analyze(x, st, require_all=False, with_maps=False); return list(log), a
lw, aw = run(np.array(w.vertices[an.vertices]))
fn, kw = find_attack("uniform_noise")
for seed in (1, 2):
    xv, _ = fn(np.array(w.vertices), w.faces, percent=0.3, seed=seed)
    ln, a1 = run(xv[an.vertices])
    print("marked", list(aw.patch_ids), "noisy", list(a1.patch_ids))
    key_ = lambda e: (e[0], e[1], e[2] is None) if e[0] == "faces" else e
    for i, (x, y) in enumerate(zip(lw, ln)):
        if key_(x) != key_(y):
            print("first difference at", i); print(" marked:", lw[max(0,i-2):i+4]); print(" noisy: ", ln[max(0,i-2):i+4]); break
