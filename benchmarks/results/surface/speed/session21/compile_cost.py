"""Per new key, a 'warm' embedding's time the first time and again (same key): the
difference is what the new compiled shapes cost; and the compile count (bunny)."""
import sys, time, logging, json
sys.path.insert(0, "/work/main/benchmarks")
import jax, numpy as np, jaxmark
from bench_surface import load
count = {"n": 0, "t": 0.0, "names": {}}
class H(logging.Handler):
    def emit(self, rec):
        msg = rec.getMessage()
        if msg.startswith("Finished XLA compilation of"):
            count["n"] += 1
            nm = msg.split(" ")[4]; count["names"][nm] = count["names"].get(nm, 0) + 1
jax.config.update("jax_log_compiles", True)
for name in ("jax._src.interpreters.pxla", "jax._src.dispatch", "jax"):
    lg = logging.getLogger(name); lg.addHandler(H()); lg.setLevel(logging.DEBUG); lg.propagate = False
v, f = load(sys.argv[1]); m = jaxmark.Mesh(vertices=v, faces=f)
p = jaxmark.Params(analysis="surface")
jaxmark.embed(m, "warm-up key", p)
for k in range(int(sys.argv[2])):
    key = f"bench key {k}"
    out = {"key": key}
    for rep in (0, 1):
        count["n"] = 0; count["names"] = {}
        t = time.perf_counter(); jaxmark.embed(m, key, p); dt = time.perf_counter() - t
        out[f"s{rep}"] = round(dt, 2); out[f"compiles{rep}"] = count["n"]
        if rep == 0: out["which"] = count["names"]
    print(json.dumps(out), flush=True)
