"""python benchmarks/results/surface/lattice-floor/simulate.py MESH KEY

Simulation (linear model of the surface analysis): the paper's pseudo-multiplicative
lattice against an asinh-companded dithered lattice, at equal simulated MRMS, under the
paper's uniform noise. B = the analysis' full derivative maps (quadrature + frame) on the
ORIGINAL mesh; embedding = min-norm (vertex-area metric) normal moves to the targets;
attack = B (normal component of the real noise draw). Low band (n <= N_L) only."""
import sys, numpy as np, jax, jaxmark
from jaxmark.scheme.watermark import analyzer_for, _streams
from jaxmark.scheme.embedder import watermarks
from jaxmark.scheme.lattice import embed_coefficients
from jaxmark.scheme.detection_ratio import quantization_residuals
from jaxmark.scheme.tail import log_tail_saddlepoint
from jaxmark.spheroidal.legendre import degrees_orders
from jaxmark.mesh.geometry import vertex_areas
from jaxmark.attacks import find_attack

mesh_name, key = sys.argv[1], sys.argv[2]
m = jaxmark.load_mesh(mesh_name if "/" in mesh_name else f"/work/shared/meshes/{mesh_name}")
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
B = np.vstack(Bs)  # (R, n)
area = vertex_areas(y0, an.faces)
Ainv = 1.0 / area
G = (B * Ainv) @ B.T
Gp = np.linalg.pinv(G, rcond=1e-12)
bb = y0.max(0) - y0.min(0); diag = np.linalg.norm(bb)
normals = an.step_directions(a)

def mrms(e):
    du = Ainv * (B.T @ (Gp @ e))
    return np.sqrt((area * du * du).sum() / area.sum()) / diag

def mult_targets(c):
    t, moved = (np.asarray(v) for v in embed_coefficients(C0, W, c, p.t_min))
    return t

def asinh_targets(c, u0):
    L = np.log1p(c) - np.log1p(-c)
    d = 0.5 * (W + 1.0)
    yv = np.arcsinh(C0 / u0) / L - d
    return u0 * np.sinh((np.round(yv) + d) * L)

def mult_detect(coef, c, w=W):
    _, _, v, inl = (np.asarray(t) for t in quantization_residuals(coef, w, c, p.t_min))
    wt = np.abs(coef)
    D = np.nansum(np.where(inl, wt * v, 0)) / wt[inl].sum()
    return D, float(log_tail_saddlepoint(D, wt, inl, c)) / np.log(10), int(inl.sum())

def asinh_detect(coef, c, u0, w=W):
    L = np.log1p(c) - np.log1p(-c)
    d = 0.5 * (w + 1.0)
    yv = np.arcsinh(coef / u0) / L - d
    r = yv - np.round(yv)
    v = 1 - 2 * np.abs(r)
    wt = np.sqrt(coef**2 + u0**2)
    D = (wt * v).sum() / wt.sum()
    return D, float(log_tail_saddlepoint(D, wt, np.ones_like(wt, bool), 1e-9)) / np.log(10), len(v)

fn, _ = find_attack("uniform_noise")
noise = {}
for lev in (0.3, 0.7):
    for seed in range(1, 4):
        xn, _ = fn(np.array(m.vertices), m.faces, percent=lev, seed=seed)
        yn = a.frame.apply(xn[an.vertices])
        du = ((yn - y0) * normals).sum(1)
        noise[(lev, seed)] = B @ du
print(f"{mesh_name} {key}: R={len(C0)} rows, |C0| median {np.median(np.abs(C0)):.2e}, noise-0.3 |dc| median {np.median(np.abs(noise[(0.3,1)])):.2e}")
rng = np.random.default_rng(0)
def report(name, t, det):
    e = t - C0
    mr = mrms(e)
    row = [f"{name:28s} MRMS_sim {mr:.2e}"]
    for lev in (0.3, 0.7):
        ds = [det(t + noise[(lev, s)]) for s in range(1, 4)]
        h0 = [det(t + noise[(lev, 1)], w=rng.uniform(-1, 1, len(W)))[0] for _ in range(20)]
        row.append(f"{lev}%: D {np.mean([q[0] for q in ds]):.3f} log10Pfa {np.mean([q[1] for q in ds]):6.1f} (n {ds[0][2]}) H0 D {np.mean(h0):.3f}+-{np.std(h0):.3f}")
    print("  ".join(row), flush=True)
for c in (0.01, 0.02, 0.03):
    report(f"mult c={c}", mult_targets(c), lambda co, w=W, c=c: mult_detect(co, c, w))
s3 = np.median(np.abs(noise[(0.3, 1)]))
for c in (0.01, 0.02):
    for k in (1, 3, 10, 30):
        u0 = k * s3 / c
        report(f"asinh c={c} u0={u0:.1e}", asinh_targets(c, u0), lambda co, w=W, c=c, u0=u0: asinh_detect(co, c, u0, w))

# The same lattice by companding into the paper's: h(u) = sign(u) t (|u|/u0 + sqrt(u^2/u0^2 + 1))
def comp(u, u0, t=p.t_min):
    a = np.abs(u) / u0
    return np.where(u < 0, -1.0, 1.0) * t * (a + np.sqrt(a * a + 1))
def expand(h, u0, t=p.t_min):
    return np.sign(h) * u0 * np.sinh(np.log(np.abs(h) / t))
for c in (0.01, 0.02):
    for k in (3, 10):
        u0 = k * s3 / c
        H0c = comp(C0, u0)
        th, mv = (np.asarray(v) for v in embed_coefficients(H0c, W, c, p.t_min))
        t = expand(th, u0)
        report(f"h-comp c={c} u0={u0:.1e}", t, lambda co, w=W, c=c, u0=u0: mult_detect(comp(co, u0), c, w))
