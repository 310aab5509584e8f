import sys, numpy as np, jaxmark
from jaxmark import metrics
from jaxmark.mesh.zoo import zoo_mesh
import jaxmark.scheme.embedder as E
lam = float(sys.argv[3])
calls = {"n": 0}
orig_du = E.GramSolver.du
def du(self, resid, n, cap=np.inf):
    calls["n"] += 1
    if calls["n"] == 1 or lam == 0:
        return orig_du(self, resid, n, cap)
    return self._solve(resid, n, self._factor(lam))
E.GramSolver.du = du
name, key = sys.argv[1], sys.argv[2]
v, f = zoo_mesh(name)
p = jaxmark.Params(analysis="surface")
mk, tr = jaxmark.embed(jaxmark.Mesh(vertices=v, faces=f), f"bench key {key}", p, return_trace=True)
print(name, key, "lam", lam, "it", len(tr.d_low) - 1, "DL", np.array2string(np.round(tr.d_low, 4), max_line_width=10000), f"mrms {metrics.mrms(v, f, np.asarray(mk.vertices), f):.2e}")
