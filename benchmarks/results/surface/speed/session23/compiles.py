"""Count XLA compiles (persistent-cache misses) per key, one process, fresh cache dir."""
import os, sys, time, json, collections
os.environ["JAXMARK_CACHE_DIR"] = sys.argv[3] if len(sys.argv) > 3 else "/tmp/jmcache_fresh"
sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parents[4]))
import jax
from bench_surface import load
import jaxmark
ev = collections.Counter(); dur = collections.Counter()
def on_dur(name, secs, **kw):
    if name == "/jax/core/compile/backend_compile_duration":
        ev["compiles"] += 1; dur["compile_s"] += secs
    if name == "/jax/core/compile/jaxpr_trace_duration":
        dur["trace_s"] += secs
jax.monitoring.register_event_duration_secs_listener(on_dur)
name = sys.argv[1]; nk = int(sys.argv[2]); k0 = int(os.environ.get("K0", 0))
v, f = load(name)
params = jaxmark.Params(analysis="surface")
mesh = jaxmark.Mesh(vertices=v, faces=f)
for k in range(k0, k0 + nk):
    ev.clear(); dur.clear()
    t = time.perf_counter()
    m, tr = jaxmark.embed(mesh, f"bench key {k}", params, return_trace=True)
    te = time.perf_counter() - t
    c1, d1 = ev["compiles"], dict(dur)
    ev.clear(); dur.clear()
    t = time.perf_counter()
    d = jaxmark.detect(m, f"bench key {k}", params)
    td = time.perf_counter() - t
    print(json.dumps({"key": k, "embed_s": round(te, 2), "it": len(tr.d_low) - 1, "embed_compiles": c1,
                      **{f"embed_{a}": round(b, 2) for a, b in d1.items()},
                      "detect_s": round(td, 2), "detect_compiles": ev["compiles"]}), flush=True)
