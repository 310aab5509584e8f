import sys, collections
sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parents[4]))
from bench_surface import load
import jaxmark
import jaxmark.scheme.surface.layout as L
import jaxmark.scheme.surface.window as W
calls = collections.Counter()
orig = W.WindowTable.steps
def steps(self, c0, *a, **k):
    calls["calls"] += 1; calls["rows"] += len(c0)
    calls["chunks"] += self.chunks(c0, a[3])[1]; calls["n_chunks"] = self.n_chunks
    return orig(self, c0, *a, **k)
W.WindowTable.steps = steps
import jaxmark.scheme.surface.analysis as SA
origpf = SA.place_frame
def pf(*a, **k):
    a = list(a)
    st = a[8]
    def st2():
        calls["used"] += 1
        return st()
    a[8] = st2
    return origpf(*a, **k)
SA.place_frame = pf
for name in sys.argv[1].split(","):
    v, f = load(name)
    params = jaxmark.Params(analysis="surface")
    mesh = jaxmark.Mesh(vertices=v, faces=f)
    for key in range(3):
        calls.clear()
        d = jaxmark.detect(mesh, f"bench key {key}", params)
        print(name, key, dict(calls), flush=True)
