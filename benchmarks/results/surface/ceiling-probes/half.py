import sys, numpy as np, jaxmark
from jaxmark import metrics
from jaxmark.mesh.zoo import zoo_mesh
import jaxmark.scheme.embedder as E
frac = [float(x) for x in sys.argv[3].split(",")]
calls = {"n": 0}
orig = E.GramSolver.step
def step(self, a, resid, eps, x, cap=np.inf, directions=None):
    k = calls["n"]; calls["n"] += 1
    s = frac[k] if k < len(frac) else 1.0
    return orig(self, a, resid * s, eps, x, cap, directions)
E.GramSolver.step = step
name, key = sys.argv[1], sys.argv[2]
v, f = zoo_mesh(name)
p = jaxmark.Params(analysis="surface", anderson_memory=int(sys.argv[4]) if len(sys.argv) > 4 else 4)
mk, tr = jaxmark.embed(jaxmark.Mesh(vertices=v, faces=f), f"bench key {key}", p, return_trace=True)
print(name, key, "fractions", frac, "it", len(tr.d_low) - 1, "DL", np.array2string(np.round(tr.d_low, 4), max_line_width=10000), f"mrms {metrics.mrms(v, f, np.asarray(mk.vertices), f):.2e}")
