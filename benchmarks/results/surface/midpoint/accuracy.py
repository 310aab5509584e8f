"""The patch quadrature against a fine reference (MAX_EDGE 0.0125 L_M, no band rule), patch
frames from one analysis held: configurations (MAX_EDGE, MAX_LEVEL, TAPER_EDGE, TAPER_LEVEL),
their error per coefficient over the patch rms (median, max), relative on coefficients above
10 t_min (median, 90th percentile), and the sub-faces they integrate. Usage: accuracy.py MESH..."""
import numpy as np, jaxmark, sys
from jaxmark.mesh.zoo import zoo_mesh
from jaxmark.scheme.surface import SurfaceAnalyzer
import jaxmark.scheme.surface.quadrature as Q
PARAMS = jaxmark.Params(analysis="surface", strength=0.01)
st = jaxmark.key_streams("bench key 0")
for name in sys.argv[1:]:
    v, f = (zoo_mesh(name) if "." not in name else (lambda m: (np.asarray(m.vertices), np.asarray(m.faces)))(jaxmark.load_mesh(f"/work/shared/meshes/{name}")))
    A = SurfaceAnalyzer(len(v), f, PARAMS)
    a = A.analyze(v[A.vertices], st, with_maps=False)
    y = a.normalized
    def coeffs(me, ml, te, tl):
        Q.MAX_EDGE, Q.MAX_LEVEL, Q.TAPER_EDGE, Q.TAPER_LEVEL = me, ml, te, tl
        c = np.array([A.patch_coefficients(y, q.faces, q.frame) for q in a.patches])
        nsub = sum(len(Q.refine(y[A.faces[q.faces]], q.frame, PARAMS.taper)[0]) for q in a.patches)
        return c, nsub
    ref, nref = coeffs(0.0125, 7, 0.25, 0)
    scale = np.sqrt(np.mean(ref**2, axis=1, keepdims=True))
    for cfg in [(0.1, 3, 0.25, 0), (0.1, 3, 1.0, 3), (0.1, 3, 0.5, 3), (0.1, 3, 0.5, 4), (0.1, 3, 0.25, 5), (0.05, 4, 0.25, 0)]:
        c, n = coeffs(*cfg)
        e = np.abs(c - ref) / scale
        big = np.abs(ref) > 10 * PARAMS.t_min
        rel = (np.abs(c - ref)[big] / np.abs(ref[big]))
        print(name, cfg, "err/rms med %.1e max %.1e" % (np.median(e), e.max()), "| rel med %.1e p90 %.1e" % (np.median(rel), np.quantile(rel, .9)), "| subfaces", n, "ref", nref, flush=True)
