"""Probe: the closed loop's step cap (fraction of the displacement budget) on the zoo's
high-MRMS keys. JM_CAP env selects the fraction (0.5 = the code's)."""
import os, sys, time
import numpy as np
import jaxmark
from jaxmark import metrics
from jaxmark.mesh.zoo import zoo_mesh

for spec in sys.argv[1:]:
    name, k = spec.split(":")
    v, f = zoo_mesh(name)
    p = jaxmark.Params(analysis="surface")
    key = f"bench key {k}"
    t = time.perf_counter()
    try:
        m, tr = jaxmark.embed(jaxmark.Mesh(vertices=v, faces=f), key, p, return_trace=True)
    except ValueError as e:
        print(name, k, "cap", os.environ.get("JM_CAP", "0.5"), "FAILED", e, flush=True)
        continue
    mv = np.asarray(m.vertices)
    d = jaxmark.detect(m, key, p)
    print(name, k, "cap", os.environ.get("JM_CAP", "0.5"), "iters", len(tr.d_low) - 1,
          "mrms %.3e" % metrics.mrms(v, f, mv, f), "D_L %.4f" % d.d_low,
          "d_low trace", " ".join("%.3f" % x for x in tr.d_low),
          "rms steps", " ".join("%.1e" % x for x in tr.rms_step),
          "%.0fs load %.1f" % (time.perf_counter() - t, os.getloadavg()[0]), flush=True)
