"""How far the maps on rule R (``quadrature.JET_RULES``; the taper band unrefined, as the
embedder takes them) are from the exact maps: relative Frobenius error per patch of the
direct map and of the frame sensitivity, "bench key 0".

    python benchmarks/results/surface/speed/session22/jet_err.py MESH,MESH,...
"""
import sys
from pathlib import Path
sys.path.insert(0, str(Path(__file__).resolve().parents[4]))
import numpy as np, jaxmark
from bench_surface import load
from jaxmark.scheme.keys import key_streams
from jaxmark.scheme.surface import SurfaceAnalyzer
from jaxmark.scheme.surface.quadrature import JET_TAPER_LEVEL, patch_derivatives
p = jaxmark.Params(analysis="surface")
for name in sys.argv[1].split(","):
    v, f = load(name)
    an = SurfaceAnalyzer(len(v), f, p)
    a = an.analyze(v[an.vertices], key_streams("bench key 0"), with_maps=False)
    dirs = an.step_directions(a)
    for rule in (7, 3, 1):
        errs, gerrs = [], []
        for q in a.patches:
            args = (a.normalized, an.faces, q.faces, dirs, q.frame, p.n_high, p.taper)
            exact, g = patch_derivatives(*args)
            jet, gj = patch_derivatives(*args, JET_TAPER_LEVEL, rule)
            errs.append(np.linalg.norm(jet.matrix - exact.matrix) / np.linalg.norm(exact.matrix))
            gerrs.append(np.linalg.norm(gj - g) / np.linalg.norm(g))
        print(f"{name} rule {rule}: map error per patch {np.round(errs, 4).tolist()}; frame {np.round(gerrs, 4).tolist()}", flush=True)
