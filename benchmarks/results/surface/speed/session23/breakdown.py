"""Warm embedding time by part (monkeypatched timers), bunny by default."""
import sys, time, json, os, collections, functools
sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parents[4]))
from bench_surface import load
import jaxmark
import jaxmark.scheme.embedder as E
import jaxmark.scheme.surface.analysis as SA
import jaxmark.scheme.surface.quadrature as Q
import jaxmark.scheme.surface.frame_derivative as FD
T = collections.defaultdict(float); N = collections.Counter()
def wrap(mod, name, label=None):
    f = getattr(mod, name)
    @functools.wraps(f)
    def g(*a, **k):
        t = time.perf_counter(); r = f(*a, **k)
        if isinstance(r, tuple) and len(r) and hasattr(r[0], "block_until_ready"):
            [x.block_until_ready() for x in r if hasattr(x, "block_until_ready")]
        T[label or name] += time.perf_counter() - t; N[label or name] += 1; return r
    setattr(mod, name, g)
wrap(SA, "patch_derivatives"); wrap(SA, "frame_jacobian")
wrap(SA, "volume_moments_jacobian")
for meth in ("analyze", "with_maps", "frame_constraints", "_place", "prepare"):
    wrap(SA.SurfaceAnalyzer, meth, "an." + meth)
for meth in ("__init__", "step", "aim"):
    wrap(E.GramSolver, meth, "gram." + meth)
wrap(E, "closed_loop")
name = sys.argv[1] if len(sys.argv) > 1 else "bunny"
keys = sys.argv[2].split(",") if len(sys.argv) > 2 else ["0", "1", "2"]
v, f = load(name)
params = jaxmark.Params(analysis="surface")
mesh = jaxmark.Mesh(vertices=v, faces=f)
for k in keys:
    for warm in (0, 1):
        T.clear(); N.clear()
        t = time.perf_counter()
        m, tr = jaxmark.embed(mesh, f"bench key {k}", params, return_trace=True)
        tot = time.perf_counter() - t
    print(json.dumps({"mesh": name, "key": k, "embed_s": round(tot, 3), "it": len(tr.d_low) - 1,
                      "load": os.getloadavg()[0],
                      "parts": {a: [round(b, 3), N[a]] for a, b in sorted(T.items(), key=lambda x: -x[1])}}), flush=True)
