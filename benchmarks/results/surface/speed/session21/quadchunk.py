"""The coefficients' quadrature of one analysis' K patches, FACE_CHUNK 4096 against
smaller chunks, interleaved in one process (best of 5 per round)."""
import sys, time, os
sys.path.insert(0, "/work/main/benchmarks")
import numpy as np, jaxmark
from bench_surface import load
from jaxmark.scheme.surface import SurfaceAnalyzer, quadrature as Q
p = jaxmark.Params(analysis="surface")
sizes = [int(s) for s in sys.argv[2].split(",")]
def setn(n): Q.FACE_CHUNK = n; Q._chunks.__defaults__ = (n,)
for name in sys.argv[1].split(","):
    v, f = load(name)
    an = SurfaceAnalyzer(len(v), f, p)
    a = an.analyze(v[an.vertices], jaxmark.key_streams("bench key 0"), with_maps=False)
    xs = [a.normalized[an.faces[q.faces]] for q in a.patches]
    def quad():
        return [Q.patch_coefficients(x, q.frame, p.n_high, p.taper) for x, q in zip(xs, a.patches)]
    ref = {}
    for n in sizes:
        setn(n); ref[n] = np.array(quad())
    res = {n: [] for n in sizes}
    for rnd in range(4):
        for n in sizes:
            setn(n); ts = []
            for _ in range(5):
                t = time.perf_counter(); quad(); ts.append(time.perf_counter() - t)
            res[n].append(min(ts))
    base = ref[sizes[0]]
    for n in sizes:
        rel = np.max(np.abs(ref[n] - base)) / np.max(np.abs(base))
        print(name, n, [round(t, 4) for t in res[n]], "max rel diff vs %d: %.1e" % (sizes[0], rel), "load %.2f" % os.getloadavg()[0], flush=True)
