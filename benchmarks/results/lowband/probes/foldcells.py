"""Every fold-test call of a blind surface analysis, marked vs noisy (session 16): the
current share, the cells that are folded and their reversed/forward ratio, and a
winding-number share (`deg`: winding.py, the test of 273c0bd), which roughness does not
bias. The logs foldcells-*.log were made at b101553 (the cell rule deciding the layout)
with a prototype of the winding-number share (no tie rule for points on an edge)."""
import sys, numpy as np, jaxmark
import jaxmark.scheme.surface.charts as SC
from winding import winding_share
from jaxmark.scheme.watermark import analyzer_for, _streams
from jaxmark.attacks import find_attack
mesh_name, key, c, u0 = sys.argv[1], sys.argv[2], float(sys.argv[3]), float(sys.argv[4])
pct = float(sys.argv[5])
m = jaxmark.load_mesh(f"/work/shared/meshes/{mesh_name}")
p = jaxmark.Params(analysis="surface", strength=c, lattice_floor=u0, high_band=False)
st = _streams(key)
w = jaxmark.embed(m, st, p)
f0 = SC.fold_share
rec = []
def anatomy(xy, r):
    cell = r / 8.0  # the cell rule's cells of L_M / 8
    a = SC.signed_areas(xy)
    cen = xy.mean(axis=1)
    ij = np.floor(cen / cell).astype(np.int64); ij0 = ij.min(axis=0); ij -= ij0
    keys_ = ij[:, 0] * 1000 + ij[:, 1]
    u, inv = np.unique(keys_, return_inverse=True)
    fwd = np.bincount(inv, weights=np.maximum(a, 0.0)); rev = np.bincount(inv, weights=np.maximum(-a, 0.0))
    folded = rev > fwd / 3.0
    deg = winding_share(xy, r)
    cells = {(int(k // 1000 + ij0[0]), int(k % 1000 + ij0[1])): (round(float(fw), 6), round(float(rv / max(fw, 1e-30)), 3)) for k, fw, rv in zip(u, fwd, rev)}
    return dict(r=round(r, 4), share=round(float((fwd + rev)[folded].sum() / (fwd + rev).sum()), 5), deg=round(deg, 4), cells=cells,
                folded=sorted(k for k, (fw, q) in cells.items() if q > 1 / 3))
def fs(xy, cell):
    rec.append(anatomy(xy, cell / SC.FOLD_CELL)); return f0(xy, cell)
SC.fold_share = fs
an = analyzer_for(w.n_vertices, w.faces, p)
def run(x):
    rec.clear(); a = an.analyze(x, st, require_all=False, with_maps=False); return list(rec), list(a.patch_ids)
rm, pm = run(np.array(w.vertices[an.vertices]))
fn, kw = find_attack("uniform_noise")
for seed in (1, 2):
    xv, _ = fn(np.array(w.vertices), w.faces, percent=pct, seed=seed)
    rn, pn = run(xv[an.vertices])
    print("seed", seed, "patches marked", pm, "noisy", pn)
    for x, y in zip(rm, rn):
        new = [k for k in y["folded"] if k not in x["folded"]]
        print(f" r {x['r']} share {x['share']:.4f}->{y['share']:.4f} deg {x['deg']:.4f}->{y['deg']:.4f} folded {len(x['folded'])}->{len(y['folded'])}",
              "new:", [(k, x["cells"].get(k), y["cells"][k]) for k in new][:3])
