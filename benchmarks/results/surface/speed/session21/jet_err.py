"""Relative error of the embedder's derivative maps (taper band unrefined) against the
exact ones, per patch: ||B_jet - B||_F / ||B||_F, and the same for the frame sensitivity."""
import sys
sys.path.insert(0, "/work/main/benchmarks"); sys.path.insert(0, "/work/main/tests")
import numpy as np, jaxmark
from bench_surface import load
from jaxmark.scheme.surface import SurfaceAnalyzer
from jaxmark.scheme.surface.quadrature import patch_derivatives, JET_TAPER_LEVEL
p = jaxmark.Params(analysis="surface")
for name in sys.argv[1].split(","):
    v, f = load(name)
    an = SurfaceAnalyzer(len(v), f, p)
    a = an.analyze(v[an.vertices], jaxmark.key_streams("bench key 0"), with_maps=False)
    dirs = an.step_directions(a)
    errs = []
    for q in a.patches:
        e, g = patch_derivatives(a.normalized, an.faces, q.faces, dirs, q.frame, p.n_high, p.taper)
        c, gc = patch_derivatives(a.normalized, an.faces, q.faces, dirs, q.frame, p.n_high, p.taper, JET_TAPER_LEVEL)
        assert np.array_equal(e.columns, c.columns)
        errs.append((np.linalg.norm(c.matrix - e.matrix) / np.linalg.norm(e.matrix), np.linalg.norm(gc - g) / np.linalg.norm(g)))
    errs = np.array(errs)
    print(name, "map rel err per patch", np.round(errs[:, 0], 5).tolist(), "frame sens", np.round(errs[:, 1], 5).tolist())
