"""Session 17: the layout window kernel before (mask after the exp) and now (-inf in the
exponent), 16 windows at L_M 0.7 on the bunny; the same values, and seconds a batch.

    python benchmarks/results/surface/speed/session17/win_bench.py
"""
import time, numpy as np, jax, jax.numpy as jnp, jaxmark
from jaxmark.scheme.surface import layout as L
from jaxmark.scheme.surface import window as W
from jaxmark.scheme.watermark import analyzer_for, _streams
m = jaxmark.load_mesh(str(__import__("pathlib").Path(__file__).resolve().parents[6] / "shared" / "meshes" / "bunny.obj"))
p = jaxmark.Params(analysis="surface")
an = analyzer_for(m.n_vertices, m.faces, p)
x = np.asarray(m.vertices)[an.vertices]
pr = an.prepare(x)
surf = pr.surface
# windows around random centres at large radius
rng = np.random.default_rng(0)
vid = rng.choice(len(pr.normalized), 16)
c0 = pr.normalized[vid]
point = c0 * 1.0; direction = c0 / np.linalg.norm(c0, axis=1, keepdims=True)
radius = np.full(16, 0.7)
for rep in range(3):
    t = time.perf_counter(); out = surf.window_steps(c0, point, direction, radius); t1 = time.perf_counter() - t
    print("window_steps 16 @ r0.7", round(t1, 4))
tab = surf._windows
idx, n = tab.chunks(c0, L.window_reach(radius))
print("chunks", n, "alloc", tab.n_alloc)

from functools import partial
@partial(jax.jit, static_argnames="n_steps")
def before(x1, sq, log_area, cen, csq, nrm, idx, n, c0, point, r, s, reach, n_steps):
    inv = 1.0 / (2.0 * s * s)
    mask_d = jnp.sum(c0 * c0, axis=1)[:, None]
    reach2 = (reach * reach)[:, None]
    B = c0.shape[0]
    def sums(c):
        cc = jnp.sum(c * c, axis=1)[:, None]
        def body(j, acc):
            i = idx[j]
            inside = csq[i][None] + mask_d - 2.0 * c0 @ cen[i].T <= reach2  # (B, F)
            d2 = sq[i][None] + cc - 2.0 * c @ x1[i][:, :3].T  # (B, P)
            g = jnp.exp(log_area[i][None] - d2 * inv[:, None])  # the kernel before 17
            w = jnp.where(jnp.repeat(inside, 7, axis=1), g, 0.0)
            per_face = w.reshape(B, -1, 7).sum(axis=2)
            return acc + jnp.concatenate([w @ x1[i], per_face @ nrm[i]], axis=1)
        return jax.lax.fori_loop(0, n, body, jnp.zeros((c.shape[0], 7)))
    out = []
    c = c0
    for _ in range(n_steps):
        f = sums(c)
        mean, nvec = f[:, :3] / f[:, 3:4], f[:, 4:]
        norm = jnp.linalg.norm(nvec, axis=1)
        nu = nvec / norm[:, None]
        cos_a = jnp.sum(r * nu, axis=1)
        c = point + (jnp.sum((mean - point) * nu, axis=1) / cos_a)[:, None] * r
        out.append((norm / (2.0 * jnp.pi * s * s), cos_a, nu, c))
    return tuple(jnp.stack(t, axis=1) for t in zip(*out, strict=True))

s = L.WINDOW * radius; reach = L.window_reach(radius)
args = (jnp.asarray(idx), n, c0, point, direction, s, reach)
ref = W._window_steps(*tab._device, *args, n_steps=2)
for f in (before, W._window_steps):
    o = f(*tab._device, *args, n_steps=2); jax.block_until_ready(o)
    ts = []
    for rep in range(5):
        t = time.perf_counter(); o = f(*tab._device, *args, n_steps=2); jax.block_until_ready(o); ts.append(time.perf_counter()-t)
    print(f.__name__ if hasattr(f,'__name__') else f, np.round(ts,4), "maxdiff", max(float(jnp.max(jnp.abs(a-b))) for a,b in zip(o,ref)))
