import sys, time, os, json
import numpy as np, jaxmark
for name in sys.argv[1].split(","):
    ext = "obj" if name in ("bunny", "fandisk") else "ply"
    m = jaxmark.load_mesh(f"/work/shared/meshes/{name}.{ext}")
    for an in ("surface", "smoothed"):
        p = jaxmark.Params(analysis=an)
        jaxmark.detect(m, "bench key 0", p)
        ts = []
        for _ in range(4):
            t = time.perf_counter(); d = jaxmark.detect(m, "bench key 0", p); ts.append(time.perf_counter() - t)
        print(json.dumps(dict(tree=sys.argv[2].split("/")[-1], mesh=name, analysis=an, median=round(float(np.median(ts)), 3), all=[round(t, 3) for t in ts], d_low=d.d_low, load=round(os.getloadavg()[0], 2))), flush=True)
