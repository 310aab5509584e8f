"""How much of the loss under an attack is the layout's decisions: D_L as analysed
against D_L with the embedded layout's candidates and radii held (each frame placed
again on the attacked surface, no accept/reject test), against the clean patch frames."""
import sys, json, numpy as np, jaxmark
from jaxmark.scheme.watermark import analyzer_for, _streams, detection_from_coeffs
from jaxmark.scheme.surface.layout import Surface, place_frame
from jaxmark.scheme.surface.charts import patch_faces
from jaxmark.attacks.combined import paper_attacks
from jaxmark.spheroidal.legendre import n_coefs
mesh, u0, keys = sys.argv[1], float(sys.argv[2]), [int(k) for k in sys.argv[3].split(",")]
attacks = sys.argv[4].split(",")
tag = mesh.split(".")[0]
m = jaxmark.load_mesh(f"/work/shared/meshes/{mesh}")
import os
p = jaxmark.Params(analysis="surface", strength=float(os.environ.get("C", "0.01")), lattice_floor=u0, high_band=False)
PA = paper_attacks(similarity=False)
for k in keys:
    st = _streams(f"jaxmark-evaluate/0/{tag}/{k}/0")
    w = jaxmark.embed(m, st, p)
    an = analyzer_for(w.n_vertices, w.faces, p)
    x = np.array(w.vertices[an.vertices])
    a0 = an.analyze(x, st, with_maps=False)
    for name in attacks:
        fn, kw = PA[name]
        xv, fv = fn(np.array(w.vertices), w.faces, **kw, seed=1)
        rec = {"mesh": tag, "key": k, "attack": name}
        if len(xv) != len(w.vertices):
            d = jaxmark.detect(jaxmark.Mesh(xv, fv), st, p)
            rec["full"] = round(float(d.d_low), 4)
            print(json.dumps(rec), flush=True)
            continue
        xa = xv[an.vertices]
        a1 = an.analyze(xa, st, with_maps=False, require_all=False)
        rec["full"] = round(float(detection_from_coeffs(a1.coeffs, a1.patch_ids, st, p).d_low), 4)
        rec["same_layout"] = bool(np.array_equal(a1.patch_ids, a0.patch_ids) and np.allclose(a1.radii, a0.radii, rtol=0.05))
        y = a1.frame.apply(xa)
        surf = Surface(y, an.faces)
        c = np.zeros((len(a0.patches), n_coefs(p.n_high)))
        ok = True
        for i, q in enumerate(a0.patches):
            fr = place_frame(surf, q.point, q.direction, q.reference, q.frame.radius, 0.0)
            if isinstance(fr, str):
                ok = False; break
            faces, _ = patch_faces(surf, fr, 1e9)
            if faces is None:
                ok = False; break
            c[i, an.rows] = an.patch_coefficients(y, faces, fr)
        rec["held_layout"] = round(float(detection_from_coeffs(c, a0.patch_ids, st, p).d_low), 4) if ok else None
        print(json.dumps(rec), flush=True)
