import sys, numpy as np, jaxmark
from jaxmark.scheme.watermark import _streams, analyzer_for, detection_from_coeffs
from jaxmark.scheme.surface.forks import marginal
from jaxmark.attacks.combined import paper_attacks
mesh, u0, k, att = sys.argv[1], float(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
tag = mesh.split(".")[0]
m = jaxmark.load_mesh(f"/work/shared/meshes/{mesh}")
p = jaxmark.Params(analysis="surface", strength=0.01, lattice_floor=u0, high_band=False)
st = _streams(f"jaxmark-evaluate/0/{tag}/{k}/0")
w = jaxmark.embed(m, st, p)
an = analyzer_for(w.n_vertices, w.faces, p)
dec0 = []
a0 = an.analyze(np.array(w.vertices[an.vertices]), st, require_all=False, with_maps=False, decisions=dec0)
print("marked layout", list(zip(a0.patch_ids, np.round(a0.radii, 3))))
print("marked decisions", [(j, kk, acc, round(mm, 2)) for j, kk, acc, mm in dec0])
fn, kw = paper_attacks(similarity=False)[att]
xv, fv = fn(np.array(w.vertices), w.faces, **kw, seed=1)
an1 = analyzer_for(len(xv), fv, p)
dec = []
x1 = np.array(xv[an1.vertices])
a1 = an1.analyze(x1, st, require_all=False, with_maps=False, decisions=dec)
print("attacked layout", list(zip(a1.patch_ids, np.round(a1.radii, 3))), detection_from_coeffs(a1.coeffs, a1.patch_ids, st, p).d_low)
print("attacked decisions", [(j, kk, acc, round(mm, 2)) for j, kk, acc, mm in dec])
for jk in marginal(dec, 12):
    a = an1.analyze(x1, st, require_all=False, with_maps=False, flips=frozenset([jk]))
    print(" fork", jk, list(zip(a.patch_ids, np.round(a.radii, 3))), round(detection_from_coeffs(a.coeffs, a.patch_ids, st, p).d_low, 4))
print("decisions: attacked %d (%d with margin < 1), marked %d (%d with margin < 1)" % (
    len(dec), sum(m < 1 for *_, m in dec), len(dec0), sum(m < 1 for *_, m in dec0)))
print("rank of (3, 3) among the attacked layout's marginal decisions:", marginal(dec, 100).index((3, 3)) + 1 if (3, 3) in marginal(dec, 100) else None)
