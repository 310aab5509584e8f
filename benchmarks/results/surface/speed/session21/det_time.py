"""Warm detection seconds (5 detections after one to compile) of the shared meshes named."""
import sys, time, os, json
import numpy as np, jaxmark
p = jaxmark.Params(analysis="surface")
for name in sys.argv[1].split(","):
    ext = "obj" if name in ("bunny", "fandisk") else "ply"
    m = jaxmark.load_mesh(f"/work/shared/meshes/{name}.{ext}")
    jaxmark.detect(m, "bench key 0", p)
    ts = []
    for _ in range(5):
        t = time.perf_counter(); d = jaxmark.detect(m, "bench key 0", p); ts.append(time.perf_counter() - t)
    print(json.dumps(dict(mesh=name, src=jaxmark.__file__, median=round(float(np.median(ts)), 3), all=[round(t, 3) for t in ts], d_low=d.d_low, load=os.getloadavg()[0])), flush=True)
