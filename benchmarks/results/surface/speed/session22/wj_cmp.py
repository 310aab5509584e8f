"""window_jacobian on the bunny's largest window ("bench key 0"): the code in a worktree OLD
(argv[1]) against this checkout, ms a call (5 calls, best of 3 rounds alternated), and the
largest relative difference of the two Jacobians.

    python benchmarks/results/surface/speed/session22/wj_cmp.py /path/to/old/tree
"""
import importlib.util, sys, time
from pathlib import Path
sys.path.insert(0, str(Path(__file__).resolve().parents[4]))
import numpy as np, jax, jaxmark
from bench_surface import load
from jaxmark.scheme.surface import SurfaceAnalyzer
from jaxmark.scheme.surface import frame_derivative as FD
from jaxmark.scheme.keys import key_streams
spec = importlib.util.spec_from_file_location("oldfd", sys.argv[1] + "/jaxmark/scheme/surface/frame_derivative.py")
OLD = importlib.util.module_from_spec(spec); spec.loader.exec_module(OLD)
v, f = load("bunny")
p = jaxmark.Params(analysis="surface")
an = SurfaceAnalyzer(len(v), f, p)
a = an.analyze(v[an.vertices], key_streams("bench key 0"), with_maps=False)
y, F, dirs = a.normalized, an.faces, an.step_directions(a)
q = max(a.patches, key=lambda q: len(q.frame.support[1]))
sets = [FD.padded_corners(y, F, idx) for idx in q.frame.support]
args = [jax.device_put((t, m, dirs[F[full]])) for t, m, full in sets]
rest = (jax.device_put(q.point), jax.device_put(q.direction), jax.device_put(q.reference), q.frame.radius)
print("support sizes (padded)", [len(s[2]) for s in sets])
outs = {}
for name, M in (("old", OLD), ("new", FD)):
    outs[name] = jax.block_until_ready(M.window_jacobian(args[0], args[1], *rest))
print("max rel diff", [float(np.abs(np.asarray(x) - np.asarray(y_)).max() / np.abs(np.asarray(x)).max()) for x, y_ in zip(outs["old"], outs["new"])])
best = {"old": 1e9, "new": 1e9}
for _ in range(3):
    for name, M in (("old", OLD), ("new", FD)):
        t = time.perf_counter()
        for _ in range(5): jax.block_until_ready(M.window_jacobian(args[0], args[1], *rest))
        best[name] = min(best[name], (time.perf_counter() - t) / 5 * 1e3)
print({k: round(v_, 1) for k, v_ in best.items()}, "ms")
