"""Per-cell anatomy of the fold test on a marked mesh and under noise (session 16):
the current share and a noise-debiased share (the cells' median reversed/net ratio
taken out of every cell first). The logs were made at b101553 (the cell rule in the
analysis, as again since the revert of 273c0bd)."""
import sys, numpy as np, jaxmark
import jaxmark.scheme.surface.charts as SC
from jaxmark.scheme.watermark import analyzer_for, _streams
from jaxmark.attacks import find_attack
mesh_name, key, c, u0 = sys.argv[1], sys.argv[2], float(sys.argv[3]), float(sys.argv[4])
target_r = float(sys.argv[5])
m = jaxmark.load_mesh(f"/work/shared/meshes/{mesh_name}")
p = jaxmark.Params(analysis="surface", strength=c, lattice_floor=u0, high_band=False)
st = _streams(key)
w = jaxmark.embed(m, st, p)
f0 = SC.fold_share
rec = []
def anatomy(xy, cell):
    a = SC.signed_areas(xy)
    ij = np.floor(xy.mean(axis=1) / cell).astype(np.int64); ij -= ij.min(axis=0)
    _, inv = np.unique(ij[:, 0] * (int(ij[:, 1].max()) + 1) + ij[:, 1], return_inverse=True)
    fwd = np.bincount(inv, weights=np.maximum(a, 0.0)); rev = np.bincount(inv, weights=np.maximum(-a, 0.0))
    net = fwd - rev
    ok = net > 0
    rho = float(np.median(rev[ok] / net[ok])) if ok.any() else 0.0
    d = rho * np.maximum(net, 0.0)
    F, R = fwd - d, np.maximum(rev - d, 0.0)
    fo = R > F / 3.0
    share_d = float((F + R)[fo].sum() / (F + R).sum())
    folded = rev > fwd / 3.0
    return dict(rho=rho, mean_rev=float(rev.sum() / net.sum()), share=float((fwd + rev)[folded].sum() / (fwd + rev).sum()),
                share_debiased=share_d, n_folded=int(folded.sum()), n_folded_d=int(fo.sum()), ncell=len(fwd))
def fs(xy, cell):
    out = f0(xy, cell)
    if abs(cell / SC.FOLD_CELL - target_r) < 2e-3:
        rec.append(anatomy(xy, cell))
    return out
SC.fold_share = fs
an = analyzer_for(w.n_vertices, w.faces, p)
def run(x):
    rec.clear(); an.analyze(x, st, require_all=False, with_maps=False); return list(rec)
print("marked", run(np.array(w.vertices[an.vertices])))
fn, kw = find_attack("uniform_noise")
for pct in (0.1, 0.3, 0.7):
    for seed in (1, 2):
        xv, _ = fn(np.array(w.vertices), w.faces, percent=pct, seed=seed)
        print(pct, seed, run(xv[an.vertices]))
