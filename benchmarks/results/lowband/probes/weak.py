"""Horse trial 3 (surface, u0=0.04, low band only): which patches lose their votes under noise."""
import numpy as np, jaxmark
from jaxmark.scheme.watermark import analyzer_for, detection_from_coeffs, _streams
from jaxmark.attacks import find_attack
m = jaxmark.load_mesh("/work/shared/meshes/horse.ply")
p = jaxmark.Params(analysis="surface", strength=0.01, lattice_floor=0.04, high_band=False)
for key in ("jaxmark-evaluate/0/horse/3/0", "jaxmark-evaluate/0/horse/1/0"):
    st = _streams(key)
    w = jaxmark.embed(m, st, p)
    an = analyzer_for(w.n_vertices, w.faces, p)
    aw = an.analyze(np.array(w.vertices[an.vertices]), st, with_maps=False)
    fn, kw = find_attack("uniform_noise")
    xv, _ = fn(np.array(w.vertices), w.faces, percent=0.3, seed=1)
    a1 = an.analyze(xv[an.vertices], st, require_all=False, with_maps=False)
    print(key, "marked", list(aw.patch_ids), np.round(aw.radii, 3), "noisy", list(a1.patch_ids), np.round(a1.radii, 3))
    for i, q in enumerate(a1.patch_ids):
        d = detection_from_coeffs(a1.coeffs[i:i+1], a1.patch_ids[i:i+1], st, p)
        same = [j for j, r in zip(aw.patch_ids, aw.radii) if j == q and abs(r - a1.radii[i]) < 0.05 * r]
        print(f"  patch {q} r={a1.radii[i]:.3f} same-as-marked={bool(same)} D_L {d.d_low:.3f}")
