"""Where the real floor embedding loses against the linear simulation (bunny)."""
import sys, numpy as np, jaxmark
from jaxmark.scheme.watermark import analyzer_for, detection_from_coeffs, _streams
from jaxmark.scheme.keys import full_layout
from jaxmark.spheroidal.legendre import n_coefs
from jaxmark.attacks import find_attack
from jaxmark.mesh.geometry import vertex_areas
from jaxmark.metrics import mrms
mesh_name, key, c, u0 = sys.argv[1], sys.argv[2], float(sys.argv[3]), float(sys.argv[4])
m = jaxmark.load_mesh(f"/work/shared/meshes/{mesh_name}")
p = jaxmark.Params(analysis="surface", strength=c, lattice_floor=u0)
st = _streams(key)
w = jaxmark.embed(m, st, p)
print("MRMS metric", mrms(m.vertices, m.faces, w.vertices, w.faces))
an = analyzer_for(w.n_vertices, w.faces, p)
x0 = np.array(m.vertices[an.vertices]); xw = np.array(w.vertices[an.vertices])
a0 = an.analyze(x0, st, with_maps=True)
aw = an.analyze(xw, st, with_maps=True)
n = len(x0)
def dense(a):
    out = {}
    for pid, mp in zip(a.patch_ids, a.maps):
        full = np.zeros((mp.direct.shape[0], n)); full[:, mp.columns] = mp.matrix
        dd = np.zeros((mp.direct.shape[0], n)); dd[:, mp.direct_columns] = mp.direct
        out[int(pid)] = (full, dd)
    return out
B0 = dense(a0); Bw = dense(aw)
# energy: min-norm normal move for the achieved coefficient change, B from the original
y0 = a0.normalized; yw = a0.frame.apply(xw)
dirs0 = an.step_directions(a0)
du = ((yw - y0) * dirs0).sum(1); dt = (yw - y0) - du[:, None] * dirs0
area = vertex_areas(y0, an.faces); A = area.sum()
diag = np.linalg.norm(y0.max(0) - y0.min(0))
common = [pid for pid in a0.patch_ids if pid in set(aw.patch_ids)]
i0 = {int(q): i for i, q in enumerate(a0.patch_ids)}; iw = {int(q): i for i, q in enumerate(aw.patch_ids)}
dc = np.concatenate([aw.coeffs[iw[q], an.rows] - a0.coeffs[i0[q], an.rows] for q in common])
B = np.vstack([B0[int(q)][0] for q in common])
pred = B @ du
print(f"patches orig {list(a0.patch_ids)} marked {list(aw.patch_ids)}; linear pred of dc: rel err {np.linalg.norm(pred-dc)/np.linalg.norm(dc):.3f}")
G = (B / area) @ B.T
umin = (B.T @ np.linalg.lstsq(G, dc, rcond=1e-12)[0]) / area
rms = lambda v: np.sqrt((area * v * v).sum() / A) / diag
print(f"rms normal real {rms(du):.3e}  min-norm {rms(umin):.3e}  ratio {rms(du)/rms(umin):.2f}; tangential rms {rms(np.linalg.norm(dt,axis=1)):.3e}")
fn, kw = find_attack("uniform_noise")
for lev in (0.3, 0.7):
  for seed in (1, 2, 3):
    xv, _ = fn(np.array(w.vertices), w.faces, percent=lev, seed=seed)
    x1 = xv[an.vertices]
    a1 = an.analyze(x1, st, require_all=False, with_maps=False)
    y1 = aw.frame.apply(x1)
    held = full_layout([an.patch_coefficients(y1, q.faces, q.frame) for q in aw.patches], an.rows, n_coefs(p.n_high))
    dirs = an.step_directions(aw)
    dun = ((y1 - aw.normalized) * dirs).sum(1)
    lin_full = aw.coeffs.copy(); lin_dir = aw.coeffs.copy()
    for i, q in enumerate(aw.patch_ids):
        full, dd = Bw[int(q)]
        lin_full[i, an.rows] += full @ dun; lin_dir[i, an.rows] += dd @ dun
    det = lambda C, ids: detection_from_coeffs(C, ids, st, p)
    r = [det(a1.coeffs, a1.patch_ids), det(held, aw.patch_ids), det(lin_dir, aw.patch_ids), det(lin_full, aw.patch_ids)]
    kept = len(set(a1.patch_ids) & set(aw.patch_ids))
    # full re-analysis, common patches only
    cm = [i for i, q in enumerate(a1.patch_ids) if q in set(aw.patch_ids)]
    rc = det(a1.coeffs[cm], a1.patch_ids[cm])
    print(f"{lev}% s{seed}: full {r[0].d_low:.3f}({r[0].log10_pfa_low:.1f}) kept {kept}/{len(a1.patch_ids)} common-only {rc.d_low:.3f}({rc.log10_pfa_low:.1f}) | held {r[1].d_low:.3f}({r[1].log10_pfa_low:.1f}) lin-direct {r[2].d_low:.3f}({r[2].log10_pfa_low:.1f}) lin-full {r[3].d_low:.3f}({r[3].log10_pfa_low:.1f})", flush=True)
# energy split low/high
from jaxmark.spheroidal.legendre import degrees_orders
dn, _ = degrees_orders(p.n_high)
low_r = dn[an.rows] <= p.n_low
lowmask = np.concatenate([low_r for _ in common])
for name, msk in (("low", lowmask), ("high", ~lowmask)):
    Bm = B[msk]; Gm = (Bm / area) @ Bm.T
    um = (Bm.T @ np.linalg.lstsq(Gm, dc[msk], rcond=1e-12)[0]) / area
    print(f"min-norm for {name} band only: rms {rms(um):.3e} ({msk.sum()} rows)")
for lev in (0.3,):
  for seed in (1, 2, 3):
    xv, _ = fn(np.array(w.vertices), w.faces, percent=lev, seed=seed)
    a1 = an.analyze(xv[an.vertices], st, require_all=False, with_maps=False)
    print(seed, "noisy ids", list(a1.patch_ids), "radii", np.round(a1.radii, 3), "marked radii", np.round(aw.radii, 3))
