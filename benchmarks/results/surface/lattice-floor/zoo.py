"""python benchmarks/results/surface/lattice-floor/zoo.py U0 SHAPE[,SHAPE...]

The zoo's shapes (default size) with the surface analysis, c = 0.01 and lattice floor U0
(0: the paper's lattice), key "bench key 0": iterations, MRMS, D_L, a wrong key, and
noise 0.3% (preset B, seed 1) and Taubin 2 (preset E, seed 1) as (D_L, log10 Pfa);
one JSON line a shape, or the embedding's error."""
import json
import sys

import numpy as np

import jaxmark
from jaxmark.attacks import find_attack
from jaxmark.mesh.zoo import zoo_mesh
from jaxmark.metrics import mrms

u0, shapes = float(sys.argv[1]), sys.argv[2].split(",")
p = jaxmark.Params(analysis="surface", lattice_floor=u0)
key = "bench key 0"
for name in shapes:
    v, f = zoo_mesh(name)
    m = jaxmark.Mesh(vertices=v, faces=f)
    out = {"shape": name, "n": len(v), "u0": u0}
    try:
        w, tr = jaxmark.embed(m, key, p, return_trace=True)
    except Exception as e:  # reported, not hidden
        out["error"] = f"{type(e).__name__}: {e}"
        print(json.dumps(out), flush=True)
        continue
    d = jaxmark.detect(w, key, p)
    out.update(iters=len(tr.d_low) - 1, mrms=float(mrms(v, f, w.vertices, w.faces)),
               d_low=round(d.d_low, 4), wrong=round(jaxmark.detect(w, "other", p).d_low, 3))
    for preset in ("B_noise_0.3", "E_taubin_2"):
        fn, kw = find_attack(preset)
        va, fa = fn(np.array(w.vertices), np.array(w.faces), seed=1, **kw)
        da = jaxmark.detect(jaxmark.Mesh(vertices=va, faces=fa), key, p)
        out[preset[0]] = (round(da.d_low, 3), round(da.log10_pfa_low, 1))
    print(json.dumps(out), flush=True)
