"""The embedder's patch-frame Jacobians (window and curvature fit) on the bunny: every
frame_jacobian call of one embedding ("bench key 0", surface analysis) replayed warm;
best of 5 over all calls, with its argument sizes. Run on each code tree."""

import os
import time

import jax

import jaxmark
from jaxmark.scheme.surface import analysis as A

m = jaxmark.load_mesh(os.environ.get("MESH", "/work/shared/meshes/bunny.obj"))
p = jaxmark.Params(analysis="surface")
calls = []
orig = A.frame_jacobian


def record(*a):
    calls.append(a)
    return orig(*a)


A.frame_jacobian = record
jaxmark.embed(m, "bench key 0", p)
A.frame_jacobian = orig
sizes = [[s[0].shape[0] for s in c if isinstance(s, tuple)] for c in calls]
ts = []
for _ in range(5):
    t = time.perf_counter()
    for c in calls:
        jax.block_until_ready(orig(*c))
    ts.append(time.perf_counter() - t)
print(f"{len(calls)} calls, padded face sets per call {sizes}; best of 5 {min(ts):.3f} s "
      f"(all: {' '.join(f'{t:.3f}' for t in ts)}), load {os.getloadavg()[0]:.1f}")
