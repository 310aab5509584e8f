"""Which rows make the loop's correction dear: after the first step, the correction's
squared min-norm cost r^T G^-1 r split by (degree, |order|) of the rows."""
import sys, numpy as np, jaxmark, scipy.linalg as sla
from jaxmark.mesh.zoo import zoo_mesh
from jaxmark.scheme.watermark import analyzer_for, _streams
from jaxmark.scheme.embedder import aimed_rows, GramSolver, strengths, watermarks, embed_rule
from jaxmark.mesh.geometry import vertex_areas
from jaxmark.spheroidal.legendre import degrees_orders
name, key = sys.argv[1], sys.argv[2]
v, f = zoo_mesh(name)
p = jaxmark.Params(analysis="surface")
an = analyzer_for(len(v), f, p)
dn, dm = degrees_orders(p.n_high)
deg, order = dn[an.rows], np.abs(dm[an.rows])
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
nr = len(an.rows); K = len(R)
def split(res, label):
    rhs = np.concatenate([(res * aims).ravel(), np.zeros(len(solver.gram) - K * nr)])
    y = sla.cho_solve(solver.factor, rhs)
    contrib = (rhs * y)[: K * nr].reshape(K, nr)
    tot = contrib.sum()
    print(label, "total r^T G^-1 r %.3e" % tot)
    groups = {}
    for i in range(nr):
        key_ = (int(deg[i]), int(order[i]))
        groups[key_] = groups.get(key_, 0.0) + contrib[:, i].sum()
    top = sorted(groups.items(), key=lambda kv: -abs(kv[1]))[:8]
    print("   by (n,|m|):", [(g, round(c / tot, 3)) for g, c in top])
    per_patch = contrib.sum(axis=1) / tot
    print("   by patch:", np.round(per_patch, 3), "radii", np.round(a.radii, 3))
split(R, "first step")
g, du = solver.step(a, R, p.eps, x0, np.inf, an.step_directions(a))
b = an.analyze(x0 + g, s, with_maps=False)
res = np.stack([(R[k] - (b.coeffs[k] - a.coeffs[k])[an.rows]) for k in range(K)])
split(res, "correction")
# the same split by row-count share for reference
print("rows by (n,|m|) count:", sorted({(int(deg[i]), int(order[i])) for i in range(nr)})[:10])
# The loop's own step for each residual (rms of du), to compare with the split above.
g1, du1 = solver.step(a, R, p.eps, x0, np.inf, an.step_directions(a))
g2, du2 = solver.step(b, res, p.eps, x0 + g, np.inf, an.step_directions(b))
print("step rms: first %.3e, correction %.3e" % (np.sqrt(np.mean(du1**2)), np.sqrt(np.mean(du2**2))))
print("correction residual per patch", np.round(np.linalg.norm(res * aims, axis=1), 8))
