"""python benchmarks/results/lowband/dc/dc_sim.py MESH KEY  (session 16, issue #15)

Distortion compensation (the scalar Costa scheme), simulated on the linear model of
the surface analysis: the asinh floor lattice with cells 1/alpha wider and each
coefficient moved alpha of the way to its lattice point, against alpha = 1 (today's
rule), at equal simulated MRMS (the move's RMS is alpha x cell, so equal c/alpha.. no:
equal c, since the cell is L / alpha and the move alpha of it). B = the analysis' full
maps on the ORIGINAL mesh; embedding = min-norm (vertex-area metric) normal moves to
the targets; attack = B (normal component of the real noise draw). Low band only.
The H0 model is today's (x uniform in its cell), so the saddlepoint tail is unchanged."""
import sys, numpy as np, jaxmark
from jaxmark.scheme.watermark import analyzer_for, _streams
from jaxmark.scheme.embedder import watermarks
from jaxmark.scheme.tail import log_tail_saddlepoint
from jaxmark.spheroidal.legendre import degrees_orders
from jaxmark.mesh.geometry import vertex_areas
from jaxmark.attacks import find_attack

mesh_name, key = sys.argv[1], sys.argv[2]
m = jaxmark.load_mesh(f"/work/shared/meshes/{mesh_name}")
p = jaxmark.Params(analysis="surface")
st = _streams(key)
an = analyzer_for(m.n_vertices, m.faces, p)
x0 = np.array(m.vertices[an.vertices])
a = an.analyze(x0, st, with_maps=True)
y0 = a.normalized
dn, dm = degrees_orders(p.n_high)
low = dn[an.rows] <= p.n_low
W = watermarks(st, p)[a.patch_ids][:, an.rows][:, low].ravel()
C0 = a.coeffs[:, an.rows][:, low].ravel()
n = len(y0)
Bs = []
for mp in a.maps:
    full = np.zeros((mp.direct.shape[0], n))
    full[:, mp.columns] = mp.matrix
    Bs.append(full[low])
B = np.vstack(Bs)
area = vertex_areas(y0, an.faces)
Ainv = 1.0 / area
Gp = np.linalg.pinv((B * Ainv) @ B.T, rcond=1e-12)
diag = np.linalg.norm(y0.max(0) - y0.min(0))
normals = an.step_directions(a)

def mrms(e):
    du = Ainv * (B.T @ (Gp @ e))
    return np.sqrt((area * du * du).sum() / area.sum()) / diag

def targets(c, u0, alpha):
    L = (np.log1p(c) - np.log1p(-c)) / alpha
    d = 0.5 * (W + 1.0)
    yv = np.arcsinh(C0 / u0) / L - d
    yt = yv + alpha * (np.round(yv) - yv)
    return u0 * np.sinh((yt + d) * L)

def detect(coef, c, u0, alpha, w=W):
    L = (np.log1p(c) - np.log1p(-c)) / alpha
    d = 0.5 * (w + 1.0)
    yv = np.arcsinh(coef / u0) / L - d
    v = 1 - 2 * np.abs(yv - np.round(yv))
    wt = np.sqrt(coef**2 + u0**2)
    D = (wt * v).sum() / wt.sum()
    return D, float(log_tail_saddlepoint(D, wt, np.ones_like(wt, bool), 1e-9)) / np.log(10)

fn, _ = find_attack("uniform_noise")
noise = {}
levels = (0.1, 0.3, 0.7, 0.9)
for lev in levels:
    for seed in range(1, 4):
        xn, _ = fn(np.array(m.vertices), m.faces, percent=lev, seed=seed)
        yn = a.frame.apply(xn[an.vertices])
        noise[(lev, seed)] = B @ (((yn - y0) * normals).sum(1))
s3 = np.median(np.abs(noise[(0.3, 1)]))
print(f"{mesh_name} {key}: R={len(C0)} rows, |C0| median {np.median(np.abs(C0)):.2e}, 0.3% |dc| median {s3:.2e}", flush=True)
rng = np.random.default_rng(0)
for c, k in ((0.01, 3), (0.01, 10), (0.02, 3)):
    u0 = k * s3 / c
    for alpha in (1.0, 0.9, 0.8, 0.7, 0.6, 0.5):
        t = targets(c, u0, alpha)
        row = [f"c={c} u0={u0:.1e} alpha={alpha:.1f} MRMS_sim {mrms(t - C0):.2e} none {detect(t, c, u0, alpha)[1]:7.1f}"]
        for lev in levels:
            ds = [detect(t + noise[(lev, s)], c, u0, alpha) for s in range(1, 4)]
            row.append(f"{lev}%: D {np.mean([q[0] for q in ds]):.3f} {np.mean([q[1] for q in ds]):6.1f}")
        h0 = [detect(t + noise[(0.3, 1)], c, u0, alpha, w=rng.uniform(-1, 1, len(W)))[0] for _ in range(20)]
        row.append(f"H0 D {np.mean(h0):.3f}+-{np.std(h0):.3f}")
        print("  ".join(row), flush=True)
