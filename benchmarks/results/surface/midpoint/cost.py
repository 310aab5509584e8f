"""What the taper band's refinement costs: warm embed and detect (second of two runs)
with TAPER_LEVEL at its default and at 0 (the band on the MAX_EDGE levels alone, as
before), in one process, default surface Params, "bench key 0". Usage: cost.py MESH..."""
import json
import os
import sys
import time

import jaxmark
import jaxmark.scheme.surface.quadrature as Q
from jaxmark.mesh.zoo import zoo_mesh

p = jaxmark.Params(analysis="surface", strength=0.01)
default = Q.TAPER_LEVEL
for name in sys.argv[1:]:
    if "." in name:
        m = jaxmark.load_mesh(f"/work/shared/meshes/{name}")
    else:
        m = jaxmark.Mesh(*zoo_mesh(name))
    for level in (default, 0):
        Q.TAPER_LEVEL = level
        for rep in range(2):
            t = time.perf_counter()
            w = jaxmark.embed(m, "bench key 0", p)
            te = time.perf_counter() - t
            t = time.perf_counter()
            d = jaxmark.detect(w, "bench key 0", p)
            td = time.perf_counter() - t
        print(json.dumps({"mesh": name, "taper_level": level, "embed_s": round(te, 2), "detect_s": round(td, 2),
                          "d_low": round(float(d.d_low), 4), "load": round(os.getloadavg()[0], 2)}), flush=True)
