"""Warm detection seconds with WINDOW_BATCH = B (interleaved B values), per mesh."""
import sys, time, json, os, numpy as np
sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parents[4]))
from bench_surface import load
import jaxmark
import jaxmark.scheme.surface.window as W
bs = [int(b) for b in sys.argv[2].split(",")]
for name in sys.argv[1].split(","):
    v, f = load(name)
    params = jaxmark.Params(analysis="surface")
    mesh = jaxmark.Mesh(vertices=v, faces=f)
    res = {b: [] for b in bs}; dl = {}
    for b in bs:
        W.WINDOW_BATCH = b; jaxmark.detect(mesh, "bench key 0", params)
    for rep in range(3):
        for key in range(3):
            for b in bs:
                W.WINDOW_BATCH = b
                t = time.perf_counter(); d = jaxmark.detect(mesh, f"bench key {key}", params)
                res[b].append(time.perf_counter() - t)
                dl.setdefault((key, b), float(d.d_low))
    same = all(dl[(k, bs[0])] == dl[(k, b)] for k in range(3) for b in bs)
    print(json.dumps({"mesh": name, "load": os.getloadavg()[0], "same_d_low": same,
                      **{f"B{b}_median": round(float(np.median(res[b])), 3) for b in bs}}), flush=True)
