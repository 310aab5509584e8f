"""cProfile of three warm bunny detections (surface analysis, "bench key 0")."""
import cProfile, pstats, time, sys
import numpy as np
import jaxmark
m = jaxmark.load_mesh("/work/shared/meshes/bunny.obj")
p = jaxmark.Params(analysis="surface")
key = "bench key 0"
for i in range(3):
    t = time.perf_counter(); d = jaxmark.detect(m, key, p); print("detect", time.perf_counter() - t, d.d_low)
pr = cProfile.Profile(); pr.enable()
for i in range(3):
    d = jaxmark.detect(m, key, p)
pr.disable()
st = pstats.Stats(pr); st.sort_stats("cumulative").print_stats(45)
