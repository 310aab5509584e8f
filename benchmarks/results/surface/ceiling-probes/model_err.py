import sys, json, numpy as np, jaxmark
from jaxmark.mesh.zoo import zoo_mesh
from jaxmark.scheme.watermark import analyzer_for, _streams
from jaxmark.scheme.embedder import aimed_rows, GramSolver, strengths, watermarks, embed_rule
from jaxmark.mesh.geometry import vertex_areas
from jaxmark.spheroidal.legendre import degrees_orders
name, key = sys.argv[1], sys.argv[2]
v, f = zoo_mesh(name)
p = jaxmark.Params(analysis="surface")
an = analyzer_for(len(v), f, p)
deg = degrees_orders(p.n_high)[0][an.rows]
s = _streams(f"bench key {key}")
x0 = np.array(v[an.vertices])
a = an.with_maps(an.analyze(x0, s))
mass = vertex_areas(a.frame.apply(x0), an.faces)
w = watermarks(s, p); cvec = strengths(p)
R = []
for k in range(len(a.patch_ids)):
    t, moved = (np.asarray(q) for q in embed_rule(a.coeffs[k], w[a.patch_ids[k]], cvec, p))
    R.append((np.where(moved, t, a.coeffs[k]) - a.coeffs[k])[an.rows])
R = np.stack(R)
solver = GramSolver(a, mass, len(an.rows), an.frame_constraints(a))
aims = np.stack([aimed_rows(solver.block(k), deg, p.n_low, p.high_band) for k in range(len(R))])
solver.aim(aims)
for scale in (1.0, 0.1):
    g, du = solver.step(a, R * scale, p.eps, x0, np.inf, an.step_directions(a))
    b = an.analyze(x0 + g, s, with_maps=False)
    print("scale", scale, "patches", a.patch_ids, b.patch_ids, "radii change", np.round(b.radii / a.radii - 1, 5))
    for k in range(len(R)):
        act = (b.coeffs[k] - a.coeffs[k])[an.rows] * aims[k]
        pred = R[k] * scale * aims[k]
        err = np.linalg.norm(act - pred) / np.linalg.norm(pred)
        fr_a, fr_b = a.patches[k].frame, b.patches[k].frame
        print(f"  patch {a.patch_ids[k]} r {a.radii[k]:.3f} |pred| {np.linalg.norm(pred):.2e} rel model err {err:.3f} centre move/L {np.linalg.norm(fr_b.centre-fr_a.centre)/a.radii[k]:.2e} k {fr_a.curvature if hasattr(fr_a,'curvature') else ''}")
