import sys, os, numpy as np, jaxmark
from jaxmark.mesh.zoo import zoo_mesh
from jaxmark.scheme.watermark import analyzer_for, _streams
from jaxmark.scheme.embedder import aimed_rows, GramSolver, strengths, watermarks
from jaxmark.scheme.lattice import embed_coefficients
from jaxmark.mesh.geometry import vertex_areas
from jaxmark.spheroidal.legendre import degrees_orders
if os.path.exists(sys.argv[1]):
    m0 = jaxmark.load_mesh(sys.argv[1]); v, f = np.asarray(m0.vertices), np.asarray(m0.faces)
else:
    v, f = zoo_mesh(sys.argv[1])
p = jaxmark.Params(analysis="surface")
an = analyzer_for(len(v), f, p)
deg = degrees_orders(p.n_high)[0][an.rows]
def comp(u, U):
    a = np.abs(u); l = np.where(a <= U, np.log(np.maximum(a, 1e-300)), np.log(U) + (a - U) / U)
    return np.where(u == 0, 0, np.sign(u) * np.exp(l))
def expd(h, U):
    a = np.abs(h); x = np.where(a <= U, a, U * (1 + np.log(np.maximum(a, 1e-300) / U)))
    return np.where(h == 0, 0, np.sign(h) * x)
for key in sys.argv[2:]:
    s = _streams(f"bench key {key}")
    x0 = np.array(v[an.vertices])
    a = an.with_maps(an.analyze(x0, s))
    mass = vertex_areas(a.frame.apply(x0), an.faces)
    w = watermarks(s, p); cvec = strengths(p)
    solver = GramSolver(a, mass, len(an.rows), an.frame_constraints(a))
    aims = np.stack([aimed_rows(solver.block(k), deg, p.n_low, p.high_band) for k in range(len(a.patch_ids))])
    solver.aim(aims)
    for U in (np.inf, 2e-2, 1e-2, 5e-3, 2.5e-3):
        R = []
        for k in range(len(a.patch_ids)):
            u = a.coeffs[k]; h = comp(u, U) if np.isfinite(U) else u
            t, moved = (np.asarray(q) for q in embed_coefficients(h, w[a.patch_ids[k]], cvec, p.t_min))
            tu = expd(t, U) if np.isfinite(U) else t
            R.append(np.where(moved, tu - u, 0.0)[an.rows])
        du = solver.du(np.stack(R), len(x0))
        print(f"{sys.argv[1][-12:]} key {key} U1 {U:.1e}: first-step du rms {np.sqrt((mass*du**2).sum()/mass.sum()):.2e} max {np.abs(du).max():.2e}", flush=True)
