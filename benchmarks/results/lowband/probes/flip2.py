import sys, numpy as np, jaxmark
import jaxmark.scheme.surface.analysis as SA
from jaxmark.scheme.watermark import analyzer_for, _streams
from jaxmark.attacks import find_attack
m = jaxmark.load_mesh("/work/shared/meshes/horse.ply")
p = jaxmark.Params(analysis="surface", strength=0.01, lattice_floor=0.04, high_band=False)
st = _streams("jaxmark-evaluate/0/horse/3/0")
w = jaxmark.embed(m, st, p)
log = []
pf0, pa0 = SA.place_frame, SA.patch_faces
def pf(surface, point, d, ref, r, mc, hits, ct, steps):
    out = pf0(surface, point, d, ref, r, mc, hits, ct, steps)
    log.append(("frame", tuple(np.round(point, 4)), round(r, 4), out if isinstance(out, str) else "ok"))
    return out
def pa(surface, fr, ratio):
    faces, share = pa0(surface, fr, ratio)
    log.append(("faces", round(fr.radius, 4), faces is None, round(share, 4)))
    return faces, share
SA.place_frame, SA.patch_faces = pf, pa
an = analyzer_for(w.n_vertices, w.faces, p)
def run(x):
    log.clear(); an.analyze(x, st, require_all=False, with_maps=False); return list(log)
lw = run(np.array(w.vertices[an.vertices]))
fn, kw = find_attack("uniform_noise")
xv, _ = fn(np.array(w.vertices), w.faces, percent=0.3, seed=1)
ln = run(xv[an.vertices])
key_ = lambda e: e[:3] if e[0] == "faces" else e
for i, (x, y) in enumerate(zip(lw, ln)):
    if key_(x) != key_(y):
        print("first difference at", i); print(" marked:", lw[max(0,i-1):i+2]); print(" noisy: ", ln[max(0,i-1):i+2]); break
