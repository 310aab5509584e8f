"""python layoutkeep.py MESH C U0 TRIAL... : for Table I trial keys (surface analysis, low band
only), which patches the noisy mesh keeps (same candidate, radius within 5%) and each patch's
D_L under noise 0.3% and 0.7% (seed 1), marked vs noisy (session 16)."""
import sys, numpy as np, jaxmark
from jaxmark.scheme.watermark import analyzer_for, detection_from_coeffs, _streams
from jaxmark.attacks import find_attack
mesh, c, u0 = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
m = jaxmark.load_mesh(f"/work/shared/meshes/{mesh}")
p = jaxmark.Params(analysis="surface", strength=c, lattice_floor=u0, high_band=False)
fn, kw = find_attack("uniform_noise")
for trial in sys.argv[4:]:
    key = f"jaxmark-evaluate/0/{mesh.split('.')[0]}/{trial}/0"
    st = _streams(key)
    w = jaxmark.embed(m, st, p)
    an = analyzer_for(w.n_vertices, w.faces, p)
    aw = an.analyze(np.array(w.vertices[an.vertices]), st, with_maps=False)
    for pct in (0.3, 0.7):
        xv, _ = fn(np.array(w.vertices), w.faces, percent=pct, seed=1)
        a1 = an.analyze(xv[an.vertices], st, require_all=False, with_maps=False)
        dall = detection_from_coeffs(a1.coeffs, a1.patch_ids, st, p)
        rows = []
        for i, q in enumerate(a1.patch_ids):
            d = detection_from_coeffs(a1.coeffs[i:i+1], a1.patch_ids[i:i+1], st, p)
            same = any(j == q and abs(r - a1.radii[i]) < 0.05 * r for j, r in zip(aw.patch_ids, aw.radii))
            rows.append(f"{q}{'' if same else '*'}:{d.d_low:.2f}")
        print(f"{key} {pct}% D_L {dall.d_low:.3f} ({dall.log10_pfa_low:.1f}) marked {list(map(int, aw.patch_ids))} noisy [{' '.join(rows)}]", flush=True)
