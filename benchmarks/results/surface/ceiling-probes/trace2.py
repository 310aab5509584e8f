import sys, json, numpy as np, jaxmark
from jaxmark.mesh.zoo import zoo_mesh
import jaxmark.scheme.embedder as E
name, key = sys.argv[1], sys.argv[2]
orig = E.GramSolver.step
def step(self, a, resid, eps, x, cap=np.inf, directions=None):
    out = orig(self, a, resid, eps, x, cap, directions)
    print("   ids", a.patch_ids, "|resid| per patch", np.array2string(np.linalg.norm(resid, axis=1), precision=2), "du rms", f"{np.sqrt(np.mean(out[1]**2)):.2e}", "cap", f"{cap:.2e}", "max|du|", f"{np.abs(out[1]).max():.2e}")
    return out
E.GramSolver.step = step
oi = E.GramSolver.__init__
def init(self, *a, **k):
    print("   (new GramSolver)"); oi(self, *a, **k)
E.GramSolver.__init__ = init
v, f = zoo_mesh(name)
p = jaxmark.Params(analysis="surface", anderson_memory=0)
mk, tr = jaxmark.embed(jaxmark.Mesh(vertices=v, faces=f), f"bench key {key}", p, return_trace=True, callback=print)
