"""Distinct compiled shapes per jitted function, after each key (one process)."""
import os, sys, json, importlib, pkgutil
os.environ.setdefault("JAXMARK_CACHE_DIR", "/tmp/jaxmark-shapes-cache")
sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parents[4]))
from bench_surface import load
import jaxmark, jaxmark.scheme.surface.analysis
mods = []
for m in pkgutil.walk_packages(jaxmark.__path__, "jaxmark."):
    if m.name.endswith("__main__"): continue
    try: mods.append(importlib.import_module(m.name))
    except Exception: pass
jitted = {}
for mod in mods:
    for k, v in vars(mod).items():
        if hasattr(v, "_cache_size") and getattr(v, "__module__", "") == mod.__name__:
            jitted[f"{mod.__name__.split('.')[-1]}.{k}"] = v
name, nk = sys.argv[1], int(sys.argv[2])
v, f = load(name)
params = jaxmark.Params(analysis="surface")
mesh = jaxmark.Mesh(vertices=v, faces=f)
prev = {}
for k in range(nk):
    jaxmark.embed(mesh, f"bench key {k}", params)
    now = {n: fn._cache_size() for n, fn in jitted.items()}
    new = {n: c - prev.get(n, 0) for n, c in now.items() if c - prev.get(n, 0)}
    print(k, json.dumps(new), flush=True)
    prev = now
print("total", json.dumps({n: c for n, c in prev.items() if c}))
