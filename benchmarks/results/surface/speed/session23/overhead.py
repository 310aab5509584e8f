"""In-process: the same analysis parts with jaxmark.kernel_cache on and off (set_folder(None)), alternated."""
import sys, time, json, os, numpy as np
sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parents[4]))
from bench_surface import load
import jaxmark
from jaxmark import kernel_cache
from jaxmark.scheme.surface import SurfaceAnalyzer
name = sys.argv[1]
v, f = load(name)
params = jaxmark.Params(analysis="surface")
an = SurfaceAnalyzer(len(v), f, params)
x = v[an.vertices]
streams = jaxmark.key_streams("bench key 0")
folder = kernel_cache._folder()
res = {"on": {"analyze": [], "maps": []}, "off": {"analyze": [], "maps": []}}
for mode in ("on", "off") * 6:
    kernel_cache.set_folder(folder if mode == "on" else None)
    t = time.perf_counter(); a = an.analyze(x, streams, with_maps=False); t1 = time.perf_counter()
    an.with_maps(a); t2 = time.perf_counter()
    res[mode]["analyze"].append(t1 - t); res[mode]["maps"].append(t2 - t1)
print(json.dumps({m: {k: [round(min(v), 3), round(float(np.median(v)), 3)] for k, v in d.items()} for m, d in res.items()}), os.getloadavg()[0])
