"""The layout's curvature fit: the code before session 20 (every rule point gathered
from the Surface's stored (m, 7, 3) points, then projected; inline below) against
Surface.curvature (corners taken into the patch frame, the rule points formed there),
on the 9 fits of a warm bunny detection (default surface analysis, "bench key 0").

    python benchmarks/results/surface/speed/session20/curvature_fit.py [MESH]
"""

import os
import sys
import time

import numpy as np

import jaxmark
from jaxmark.scheme.surface import layout as L

mesh = sys.argv[1] if len(sys.argv) > 1 else "/work/shared/meshes/bunny.obj"
m = jaxmark.load_mesh(mesh)
p = jaxmark.Params(analysis="surface")
calls = []
new = L.Surface.curvature


def record(self, *a):
    calls.append((self, a))
    return new(self, *a)


L.Surface.curvature = record
jaxmark.detect(m, "bench key 0", p)
L.Surface.curvature = new


def before(self, c, e1, e2, nu, radius):
    idx = np.asarray(self.tree.query_ball_point(c, radius + np.sqrt(self.reach2)), dtype=np.int64)
    tri = self.vertices[self.faces[idx]]
    inner = np.max(np.einsum("fcd,fcd->fc", tri - c, tri - c), axis=1) <= radius * radius
    pts = [self.points[idx[inner]].reshape(-1, 3)]
    area = [self.point_area[idx[inner]].ravel()]
    if not inner.all():
        cut = tri[~inner]
        pts.append(np.einsum("kj,fjd->fkd", L.FIT_POINTS, cut).reshape(-1, 3))
        area.append((self.area[idx[~inner]][:, None] * L.FIT_WEIGHTS[None, :]).ravel())
    d = np.concatenate(pts) - c
    a = np.concatenate(area)
    w = np.maximum(1.0 - np.sum(d * d, axis=1) / radius**2, 0.0) ** 2 * a
    t2, h = (d @ e1) ** 2 + (d @ e2) ** 2, d @ nu
    sw, st, stt, sh, sth = w.sum(), w @ t2, w @ (t2 * t2), w @ h, w @ (t2 * h)
    return float(-2.0 * (sw * sth - st * sh) / (sw * stt - st * st)), idx


def best_of(fn, n=7):
    ts = []
    for _ in range(n):
        t = time.perf_counter()
        out = [fn(s, *a) for s, a in calls]
        ts.append(time.perf_counter() - t)
    return min(ts), out


print(f"{len(calls)} fits, faces used per fit: {[len(new(s, *a)[1]) for s, a in calls]}")
for rep in range(3):
    t0, o0 = best_of(before)
    t1, o1 = best_of(new)
    print(f"rep {rep}: before {t0:.3f} s, now {t1:.3f} s (best of 7, all fits), "
          f"load {os.getloadavg()[0]:.1f}")
print("largest relative change of k:", max(abs(a[0] - b[0]) / abs(a[0]) for a, b in zip(o0, o1)))
print("same faces:", all(np.array_equal(a[1], b[1]) for a, b in zip(o0, o1)))
