"""Probe: Gauss-Newton steps toward the minimum-norm TOTAL displacement from x0 (each step
solves B d = r + B d_k for the whole normal displacement d, so the null-space part that
earlier steps left is removed), against today's incremental steps. MRMS, iterations, D_L."""
import sys, time, json, os
sys.path.insert(0, "/work/main/benchmarks")
import numpy as np, jaxmark
from bench_surface import load
from jaxmark.scheme import embedder as E
mode = sys.argv[1]
X0 = {}
orig_loop = E.closed_loop
def loop(analyzer, x0, streams, verbose=None):
    X0["x0"] = x0.copy(); return orig_loop(analyzer, x0, streams, verbose)
E.closed_loop = loop
orig_step = E.GramSolver.step
def apply_b(self, d):
    out = []
    for terms in self.terms:
        acc = 0.0
        for cols, left, right in terms:
            t = right @ d[cols]
            acc = acc + (t if left is None else left @ t)
        out.append(acc)
    return np.stack(out)
def step(self, a, resid, eps, x, cap=np.inf, directions=None):
    if directions is None: return orig_step(self, a, resid, eps, x, cap, directions)
    y0 = a.frame.apply(X0["x0"]); y = a.normalized
    dk = np.einsum("ij,ij->i", y - y0, directions)
    bd = apply_b(self, dk)
    n = len(x)
    # constraints: keep C (d_new - d_k) = 0
    rhs_res = resid + bd
    rr = rhs_res.ravel() if self.aimed is None else (rhs_res * self.aimed).ravel()
    if self.cons is not None:
        rr = np.concatenate([rr, self.cons @ dk[self.columns]])
    import scipy.linalg as sla
    yv = sla.cho_solve(self.factor, rr)
    dn = np.zeros(n); r = self.n_rows
    for k, terms in enumerate(self.terms):
        yk = yv[k * r:(k + 1) * r]
        for cols, left, right in terms:
            yt = yk if left is None else left.T @ yk
            dn[cols] += (1.0 / self.mass[cols]) * (right.T @ yt)
    if self.cons is not None:
        dn[self.columns] += self.minv_c * (self.cons.T @ yv[len(self.maps) * r:])
    du = np.zeros(n); du[self.columns] = dn[self.columns] - dk[self.columns]
    if float(np.max(np.abs(du))) > cap:
        return orig_step(self, a, resid, eps, x, cap, directions)
    cols = self.columns
    moved = a.frame.invert(a.normalized + du[:, None] * directions)
    g = np.zeros_like(x); g[cols] = moved[cols] - x[cols]
    return g, du[cols]
if mode == "total": E.GramSolver.step = step
p = jaxmark.Params(analysis="surface")
nk = int(sys.argv[3])
for name in sys.argv[2].split(","):
    v, f = load(name); mesh = jaxmark.Mesh(vertices=v, faces=f)
    for key in range(nk):
        key = f"bench key {key}"
        t = time.perf_counter()
        try:
            mk, tr = jaxmark.embed(mesh, key, p, return_trace=True)
        except Exception as e:
            print(json.dumps(dict(mode=mode, mesh=name, key=key, error=str(e)[:120])), flush=True); continue
        dt = time.perf_counter() - t
        d = jaxmark.detect(mk, key, p)
        print(json.dumps(dict(mode=mode, mesh=name, key=key, embed_s=round(dt, 2), it=len(tr.d_low) - 1,
              mrms=float(jaxmark.metrics.mrms(v, f, np.asarray(mk.vertices), f)), d_low=float(d.d_low))), flush=True)
