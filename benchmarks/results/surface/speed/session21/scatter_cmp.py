"""The derivative maps with the sparse scatter (working tree) against np.add.at (HEAD's
quadrature.py loaded beside it): equal to rounding, and the time of one set of maps'
patch_derivatives, interleaved (best of 3 per round)."""
import sys, time, os, importlib.util
sys.path.insert(0, "/work/main/benchmarks")
import numpy as np, jaxmark
from bench_surface import load
from jaxmark.scheme.surface import SurfaceAnalyzer, quadrature as new
spec = importlib.util.spec_from_file_location("quad_old", "/work/p21/quad_old.py")
old = importlib.util.module_from_spec(spec); spec.loader.exec_module(old)
p = jaxmark.Params(analysis="surface")
for name in sys.argv[1].split(","):
    v, f = load(name)
    an = SurfaceAnalyzer(len(v), f, p)
    a = an.analyze(v[an.vertices], jaxmark.key_streams("bench key 0"), with_maps=False)
    dirs = an.step_directions(a)
    def run(mod):
        return [mod.patch_derivatives(a.normalized, an.faces, q.faces, dirs, q.frame, p.n_high, p.taper, new.JET_TAPER_LEVEL) for q in a.patches]
    A, B = run(old), run(new)
    rel = max(np.abs(x[0].matrix - y[0].matrix).max() / np.abs(x[0].matrix).max() for x, y in zip(A, B))
    same_cols = all(np.array_equal(x[0].columns, y[0].columns) for x, y in zip(A, B))
    sens = max(np.abs(x[1] - y[1]).max() for x, y in zip(A, B))
    ts = {"add.at": [], "sparse": []}
    for rnd in range(3):
        for lab, mod in (("add.at", old), ("sparse", new)):
            best = 1e9
            for _ in range(3):
                t = time.perf_counter(); run(mod); best = min(best, time.perf_counter() - t)
            ts[lab].append(round(best, 3))
    print(name, "max rel diff %.1e" % rel, "columns equal", same_cols, "sens diff %.1e" % sens, ts, "load %.2f" % os.getloadavg()[0], flush=True)
