"""The (candidate, scale) windows a detection asks for, in order, and which are accepted."""
import sys, json
sys.path.insert(0, "/work/main/benchmarks")
import numpy as np, jaxmark
from bench_surface import load
from jaxmark.scheme.surface import analysis as A, layout as L
orig_pf = A.place_frame
seq = []
def pf(surface, point, direction, reference, radius, mc, hits=None, ct=None, steps=None, report=None, lenient=False):
    tag = [None]
    def st():
        tag[0] = len(seq); seq.append([float(radius), None, [round(float(t), 9) for t in point]]); return steps()
    out = orig_pf(surface, point, direction, reference, radius, mc, hits, ct, st if steps else None, report, lenient)
    if tag[0] is not None:
        seq[tag[0]][1] = out if isinstance(out, str) else "placed"
    return out
A.place_frame = pf
p = jaxmark.Params(analysis="surface")
for name in sys.argv[1].split(","):
    v, f = load(name)
    for key in range(5):
        seq.clear()
        jaxmark.detect(jaxmark.Mesh(vertices=v, faces=f), f"bench key {key}", p)
        print(json.dumps(dict(mesh=name, key=key, seq=seq)))
