"""cProfile of one warm set of derivative maps (with_maps) of the bunny, "bench key 0"."""
import cProfile, pstats, time
import jaxmark
from jaxmark.scheme.surface import SurfaceAnalyzer
m = jaxmark.load_mesh("/work/shared/meshes/bunny.obj")
import numpy as np
v, f = np.asarray(m.vertices), np.asarray(m.faces)
p = jaxmark.Params(analysis="surface")
an = SurfaceAnalyzer(len(v), f, p)
st = jaxmark.key_streams("bench key 0")
a = an.analyze(v[an.vertices], st, with_maps=False)
an.with_maps(a)
t = time.perf_counter(); an.with_maps(a); print("with_maps warm", time.perf_counter() - t)
pr = cProfile.Profile(); pr.enable()
an.with_maps(a)
pr.disable()
pstats.Stats(pr).sort_stats("tottime").print_stats(14)
