"""python benchmarks/results/surface/lattice-floor/noise_split.py MESH KEY [C]

Where the surface analysis loses under noise: full re-analysis vs patch frames held."""
import sys, numpy as np, jaxmark
from jaxmark.scheme.watermark import analyzer_for, detection_from_coeffs, _streams
from jaxmark.attacks import find_attack
mesh_name, key = sys.argv[1], sys.argv[2]
c = float(sys.argv[3]) if len(sys.argv) > 3 else 0.01
m = jaxmark.load_mesh(f"/work/shared/meshes/{mesh_name}")
p = jaxmark.Params(analysis="surface", strength=c)
st = _streams(key)
w = jaxmark.embed(m, st, p)
an = analyzer_for(w.n_vertices, w.faces, p)
x = np.array(w.vertices[an.vertices])
a0 = an.analyze(x, st, with_maps=True)
fn, kw = find_attack("uniform_noise")
for seed in (1, 2):
    xv, _ = fn(np.array(w.vertices), w.faces, percent=0.3, seed=seed)
    x1 = xv[an.vertices]
    a1 = an.analyze(x1, st, require_all=False, with_maps=False)
    y1 = a0.frame.apply(x1)
    # frames held: W's normalization frame, W's patch frames and faces; u from noisy
    held = np.array([np.zeros(a0.coeffs.shape[1])] * len(a0.patches))
    from jaxmark.scheme.keys import full_layout
    from jaxmark.spheroidal.legendre import n_coefs
    held = full_layout([an.patch_coefficients(y1, q.faces, q.frame) for q in a0.patches], an.rows, n_coefs(p.n_high))
    # linear prediction of the direct part: B_direct @ du, du = normal component of the noise
    dirs = an.step_directions(a0)
    y0 = a0.normalized
    du = ((y1 - y0) * dirs).sum(1)
    lin = []
    for q, mp in zip(a0.patches, a0.maps):
        lin.append(mp.direct @ du[mp.direct_columns])
    lin = np.concatenate(lin)
    c0 = a0.coeffs[:, an.rows].ravel(); ch = held[:, an.rows].ravel()
    dh = ch - c0
    ok = np.abs(c0) > p.t_min
    rel = lambda d: np.median(np.abs(d[ok] / c0[ok]))
    common = [i for i, pid in enumerate(a0.patch_ids) if pid in set(a1.patch_ids)]
    j1 = {pid: i for i, pid in enumerate(a1.patch_ids)}
    cf = np.concatenate([a1.coeffs[j1[a0.patch_ids[i]], an.rows] for i in common])
    c0c = np.concatenate([a0.coeffs[i, an.rows] for i in common])
    okc = np.abs(c0c) > p.t_min
    det_full = detection_from_coeffs(a1.coeffs, a1.patch_ids, st, p)
    det_held = detection_from_coeffs(held, a0.patch_ids, st, p)
    print(f"{mesh_name} {key} c={c} seed {seed}: D_L full {det_full.d_low:.3f} ({det_full.log10_pfa_low:.1f}, {det_full.n_patches} patches, kept {len(common)}) "
          f"held {det_held.d_low:.3f} ({det_held.log10_pfa_low:.1f}); median rel change full {np.median(np.abs((cf-c0c)[okc]/c0c[okc])):.4f} held {rel(dh):.4f}; "
          f"linear-pred rel {rel(lin):.4f}; corr(held-d, lin) {np.corrcoef(dh[ok], lin[ok])[0,1]:.3f}; abs held {np.median(np.abs(dh[ok])):.2e} lin {np.median(np.abs(lin[ok])):.2e}", flush=True)
