"""Microbenchmark of the window kernel on the bunny's table: current vs variants."""
import sys, time
sys.path.insert(0, "/work/main/benchmarks")
import numpy as np, jax, jax.numpy as jnp, jaxmark
from functools import partial
from bench_surface import load
from jaxmark.scheme.surface import SurfaceAnalyzer, window as W, layout as L
v, f = load("bunny")
p = jaxmark.Params(analysis="surface")
an = SurfaceAnalyzer(len(v), f, p)
pr = an.prepare(v[an.vertices])
s = pr.surface
tab = W.WindowTable(s.centroid, s.points, s.point_area, s.normal)
rng = np.random.default_rng(0)
fi = rng.choice(len(s.centroid), 16, replace=False)
c0 = s.centroid[fi]; nrm = s.normal[fi]
point = c0 + 0.3 * nrm; direction = -nrm
radius = np.full(16, 0.5)
args = [c0, point, direction, L.WINDOW * radius, L.window_reach(radius)]
idx, n = tab.chunks(c0, args[4])
print("chunks", n, "of", tab.n_chunks)

@partial(jax.jit, static_argnames="n_steps")
def v2(x1, sq, log_area, cen, csq, nrm_, idx, n, c0, point, r, s, reach, n_steps):
    inv = 1.0 / (2.0 * s * s)
    mask_d = jnp.sum(c0 * c0, axis=1)[:, None]
    reach2 = (reach * reach)[:, None]
    b = c0.shape[0]
    def sums(c):
        cc = jnp.sum(c * c, axis=1)[:, None]
        def body(j, acc):
            i = idx[j]
            ce = cen[i]
            inside = csq[i][None] + mask_d - 2.0 * (c0[:, 0:1] * ce[None, :, 0] + c0[:, 1:2] * ce[None, :, 1] + c0[:, 2:3] * ce[None, :, 2]) <= reach2
            x = x1[i]
            d2 = sq[i][None] + cc - 2.0 * (c[:, 0:1] * x[None, :, 0] + c[:, 1:2] * x[None, :, 1] + c[:, 2:3] * x[None, :, 2])
            e = (log_area[i][None] - d2 * inv[:, None]).reshape(b, -1, 7)
            w = jnp.exp(e + jnp.where(inside, 0.0, -jnp.inf)[:, :, None])
            per_face = w.sum(axis=2)
            return acc + jnp.concatenate([w.reshape(b, -1) @ x, per_face @ nrm_[i]], axis=1)
        return jax.lax.fori_loop(0, n, body, jnp.zeros((c.shape[0], 7)))
    out = []
    c = c0
    for _ in range(n_steps):
        f_ = sums(c)
        mean, nvec = f_[:, :3] / f_[:, 3:4], f_[:, 4:]
        norm = jnp.linalg.norm(nvec, axis=1)
        nu = nvec / norm[:, None]
        cos_a = jnp.sum(r * nu, axis=1)
        c = point + (jnp.sum((mean - point) * nu, axis=1) / cos_a)[:, None] * r
        out.append((norm / (2.0 * jnp.pi * s * s), cos_a, nu, c))
    return tuple(jnp.stack(t, axis=1) for t in zip(*out, strict=True))


@partial(jax.jit, static_argnames="n_steps")
def v4(x1, sq, log_area, cen, csq, nrm_, idx, n, c0, point, r, s, reach, n_steps):
    inv = 1.0 / (2.0 * s * s)
    mask_d = jnp.sum(c0 * c0, axis=1)[:, None]
    reach2 = (reach * reach)[:, None]
    b = c0.shape[0]
    # per point: (x, y, z, 1, nx, ny, nz)
    xn = jnp.concatenate([x1, jnp.repeat(nrm_, 7, axis=1)], axis=2)
    def sums(c):
        cc = jnp.sum(c * c, axis=1)[:, None]
        def body(j, acc):
            i = idx[j]
            inside = csq[i][None] + mask_d - 2.0 * c0 @ cen[i].T <= reach2  # (B, F)
            d2 = sq[i][None] + cc - 2.0 * c @ x1[i][:, :3].T  # (B, P)
            e = (log_area[i][None] - d2 * inv[:, None]).reshape(b, -1, 7)
            w = jnp.exp(e + jnp.where(inside, 0.0, -jnp.inf)[:, :, None])
            return acc + w.reshape(b, -1) @ xn[i]
        return jax.lax.fori_loop(0, n, body, jnp.zeros((c.shape[0], 7)))
    out = []
    c = c0
    for _ in range(n_steps):
        f_ = sums(c)
        mean, nvec = f_[:, :3] / f_[:, 3:4], f_[:, 4:]
        norm = jnp.linalg.norm(nvec, axis=1)
        nu = nvec / norm[:, None]
        cos_a = jnp.sum(r * nu, axis=1)
        c = point + (jnp.sum((mean - point) * nu, axis=1) / cos_a)[:, None] * r
        out.append((norm / (2.0 * jnp.pi * s * s), cos_a, nu, c))
    return tuple(jnp.stack(t, axis=1) for t in zip(*out, strict=True))

dev = tab._device
jargs = [jnp.asarray(a) for a in args]
def run(fn):
    out = fn(*dev, jnp.asarray(idx), n, *jargs, n_steps=2); jax.block_until_ready(out); return out
for name, fn in [("current", W._window_steps), ("v4", v4), ("current", W._window_steps)]:
    ref = run(fn)
    ts = []
    for _ in range(7):
        t = time.perf_counter(); o = run(fn); ts.append(time.perf_counter() - t)
    print(name, "best %.4f median %.4f" % (min(ts), np.median(ts)), "maxdiff", max(float(jnp.max(jnp.abs(a - b))) for a, b in zip(o, run(W._window_steps))))
