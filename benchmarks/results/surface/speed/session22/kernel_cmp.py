"""The surface quadrature's kernels, the code in a worktree OLD (argv[1]) against this
checkout: face_jet on one JET_CHUNK of random faces, face_sums on one FACE_CHUNK, the
largest relative difference of every output, and ms a call (20 calls, 2 rounds alternated).

    python benchmarks/results/surface/speed/session22/kernel_cmp.py /path/to/old/tree
"""
import time, sys, importlib.util, numpy as np, jax, jax.numpy as jnp
OLD = sys.argv[1]
from jaxmark.scheme.surface import quadrature as Q
from jaxmark.scheme.sampling import factor_tables
def load(name, path):
    spec = importlib.util.spec_from_file_location(name, path)
    m = importlib.util.module_from_spec(spec); spec.loader.exec_module(m); return m
import jaxmark.scheme.sampling as newS
oldS = load("olds", OLD + "/jaxmark/scheme/sampling.py")
sys.modules["jaxmark.scheme.sampling"] = oldS
O = load("oldq", OLD + "/jaxmark/scheme/surface/quadrature.py")
sys.modules["jaxmark.scheme.sampling"] = newS
n_max = 12; width = 0.1
rng = np.random.default_rng(0); F = Q.JET_CHUNK
xs = rng.uniform(-0.3, 0.3, (F, 3, 3)); xs[..., 2] *= 0.05
tan = rng.normal(size=(F, 3, 3, 3)) * 0.01
fv = jnp.asarray(np.r_[0,0,0, 1,0,0, 0,1,0, 0,0,1, 0.5, 0.4])
coef, trig = (jax.device_put(t) for t in factor_tables(n_max))
x = jax.device_put(xs); t_ = jax.device_put(tan)
def run(M):
    return jax.block_until_ready(M.face_jet(x, t_, fv, 0.01, coef, trig, n_max, width))
a, b = run(O), run(Q)
for u, v in zip(jax.tree.leaves(a), jax.tree.leaves(b)):
    print(u.shape, float(jnp.max(jnp.abs(u - v)) / jnp.max(jnp.abs(u))))
for rep in range(2):
    for name, M in (("old", O), ("new", Q)):
        t = time.perf_counter()
        for _ in range(20): run(M)
        print(name, (time.perf_counter() - t) / 20 * 1e3, "ms")
# face_sums
xs4 = jax.device_put(rng.uniform(-0.3, 0.3, (4096, 3, 3)))
for rep in range(2):
    for name, M in (("old", O), ("new", Q)):
        f = lambda: jax.block_until_ready(M.face_sums(xs4, fv, coef, trig, n_max, width))
        f(); t = time.perf_counter()
        for _ in range(20): f()
        print("face_sums", name, (time.perf_counter() - t) / 20 * 1e3, "ms")
print([float(jnp.max(jnp.abs(u - v)) / jnp.max(jnp.abs(u))) for u, v in zip(O.face_sums(xs4, fv, coef, trig, n_max, width), Q.face_sums(xs4, fv, coef, trig, n_max, width))])
