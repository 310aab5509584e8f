import sys, numpy as np, jaxmark
from jaxmark.mesh.zoo import zoo_mesh
from jaxmark.scheme.watermark import analyzer_for, _streams
from jaxmark.scheme.embedder import aimed_rows, GramSolver, strengths, watermarks, embed_rule
from jaxmark.mesh.geometry import vertex_areas
from jaxmark.spheroidal.legendre import degrees_orders
import os
if os.path.exists(sys.argv[1]):
    m0 = jaxmark.load_mesh(sys.argv[1]); v, f = np.asarray(m0.vertices), np.asarray(m0.faces)
else:
    v, f = zoo_mesh(sys.argv[1])
p = jaxmark.Params(analysis="surface")
an = analyzer_for(len(v), f, p)
deg = degrees_orders(p.n_high)[0][an.rows]
for key in sys.argv[2:]:
    s = _streams(f"bench key {key}")
    x0 = np.array(v[an.vertices])
    a = an.with_maps(an.analyze(x0, s))
    mass = vertex_areas(a.frame.apply(x0), an.faces)
    w = watermarks(s, p)
    cvec = strengths(p)
    R = []
    for k in range(len(a.patch_ids)):
        t, moved = (np.asarray(q) for q in embed_rule(a.coeffs[k], w[a.patch_ids[k]], cvec, p))
        t = np.where(moved, t, a.coeffs[k])
        R.append((t - a.coeffs[k])[an.rows])
    R = np.stack(R)
    solver = GramSolver(a, mass, len(an.rows), an.frame_constraints(a))
    aims = np.stack([aimed_rows(solver.block(k), deg, p.n_low, p.high_band) for k in range(len(R))])
    solver.aim(aims)
    du = solver.du(R, len(x0))
    tot = np.sqrt((mass*du**2).sum()/mass.sum())
    print(f"{sys.argv[1]} key {key}: joint du rms {tot:.2e} max {np.abs(du).max():.2e}")
    for k in range(len(R)):
        Rk = np.zeros_like(R); Rk[k] = R[k]
        duk = solver.du(Rk, len(x0))
        # band split within the patch
        Rl = np.zeros_like(R); Rl[k] = R[k]*(deg<=p.n_low)
        dul = solver.du(Rl, len(x0))
        lowrms = np.sqrt(np.mean(a.coeffs[k, an.rows][deg <= p.n_low]**2)); print(f"  patch {a.patch_ids[k]} r {a.radii[k]:.3f} lowrms {lowrms:.2e} aimed {aims[k].sum()} top {deg[aims[k]].max()} |r| {np.linalg.norm(R[k]*aims[k]):.2e} "
              f"alone-in-joint rms {np.sqrt((mass*duk**2).sum()/mass.sum()):.2e} low-only {np.sqrt((mass*dul**2).sum()/mass.sum()):.2e}")
