"""Warm time of the window's Jacobian against the curvature fit's over every
frame_jacobian call of one bunny embedding (surface analysis, "bench key 0"; the code's
argument order near, win, inner, cut, point, direction, reference, radius), best of 3."""

import os
import time

import jax

import jaxmark
from jaxmark.scheme.surface import analysis as A
from jaxmark.scheme.surface import frame_derivative as FD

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


def best(fn, n=3):
    ts = []
    for _ in range(n):
        t = time.perf_counter()
        for c in calls:
            jax.block_until_ready(fn(c))
        ts.append(time.perf_counter() - t)
    return min(ts)


def window(c):
    return FD.window_jacobian(c[0], c[1], *c[4:])


heads = {id(c): window(c)[0] for c in calls}
tw = best(window)
tc = best(lambda c: FD.curvature_jacobian(c[2], c[3], heads[id(c)], c[7]))
print(f"{len(calls)} calls: window_jacobian {tw:.3f} s, curvature_jacobian {tc:.3f} s "
      f"(all calls, best of 3), load {os.getloadavg()[0]:.1f}")
