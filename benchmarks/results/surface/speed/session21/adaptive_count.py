import sys
sys.path.insert(0, "/work/main/benchmarks")
import numpy as np, jaxmark
from bench_surface import load
from jaxmark.scheme.surface import SurfaceAnalyzer, quadrature as Q
from jaxmark.scheme.sampling import sub_triangles
from jaxmark.scheme.surface.charts import chart_xy
p = jaxmark.Params(analysis="surface")
def band_of(xs, frame, width):
    R = frame.radius
    longest = np.max(np.linalg.norm(xs - np.roll(xs, 1, axis=1), axis=2), axis=1)
    xy = chart_xy(xs.reshape(-1, 3), frame.centre, frame.e1, frame.e2, frame.normal, frame.curvature)
    l = np.hypot(xy[:, 0], xy[:, 1]).reshape(-1, 3)
    return (l.max(axis=1) >= (1.0 - width) * R) & (l.min(axis=1) - 0.5 * longest <= R), longest
def adaptive(xs, frame, width):
    R = frame.radius
    target = Q.refinement(xs, frame, width)  # uniform level per face
    base = np.minimum(Q._levels(np.max(np.linalg.norm(xs - np.roll(xs, 1, axis=1), axis=2), axis=1), Q.MAX_EDGE * R), Q.MAX_LEVEL)
    total = 0
    cur, tl, bl = xs, target, base
    lev = 0
    b1 = sub_triangles(1)
    while len(cur):
        band, _ = band_of(cur, frame, width)
        need = (lev < bl) | ((lev < tl) & band)
        total += int((~need).sum())
        cur = np.einsum("sji,fid->fsjd", b1, cur[need]).reshape(-1, 3, 3)
        tl = np.repeat(tl[need], 4); bl = np.repeat(bl[need], 4); lev += 1
    return total
for name in sys.argv[1].split(","):
    v, f = load(name)
    an = SurfaceAnalyzer(len(v), f, p)
    a = an.analyze(v[an.vertices], jaxmark.key_streams("bench key 0"), with_maps=False)
    u = ad = 0
    for q in a.patches:
        xs = a.normalized[an.faces[q.faces]]
        u += len(Q.refine(xs, q.frame, p.taper)[0]); ad += adaptive(xs, q.frame, p.taper)
    print(name, "uniform", u, "adaptive", ad, "ratio %.2f" % (ad / u))
