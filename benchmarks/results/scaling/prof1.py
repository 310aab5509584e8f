"""Diagnostic: one detection of the fine blob with N vertices under cProfile.

JAXMARK_CACHE_DIR=off python benchmarks/results/scaling/prof1.py 1000000 smoothed
"""

import cProfile
import pstats
import sys
import time

import jaxmark
from jaxmark.mesh.zoo import fine_blob

n, kind = int(sys.argv[1]), sys.argv[2]
v, f = fine_blob(n)
mesh = jaxmark.Mesh(vertices=v, faces=f)
params = jaxmark.Params(analysis=kind)
prof = cProfile.Profile()
t = time.perf_counter()
prof.enable()
jaxmark.detect(mesh, "bench key 0", params)
prof.disable()
print("detect", time.perf_counter() - t)
stats = pstats.Stats(prof)
stats.sort_stats("tottime").print_stats(15)
stats.sort_stats("cumtime").print_stats(30)
