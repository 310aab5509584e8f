"""Bunny, surface analysis: 5 warm detections and 2 embeddings in one process (one JSON
line); run with PYTHONPATH set to the tree under test (interleaved-session12.md)."""

import json
import os
import time

import numpy as np

import jaxmark

m = jaxmark.load_mesh("/work/shared/meshes/bunny.obj")
p = jaxmark.Params(analysis="surface")
jaxmark.detect(m, "warm", p)
ds, es = [], []
for i in range(5):
    t = time.perf_counter()
    jaxmark.detect(m, f"bench key {i}", p)
    ds.append(time.perf_counter() - t)
for i in range(2):
    t = time.perf_counter()
    jaxmark.embed(m, f"bench key {i}", p)
    es.append(time.perf_counter() - t)
out = {
    "src": jaxmark.__file__.split("/jaxmark/")[0],
    "detect_median": round(float(np.median(ds)), 3),
    "detect": [round(x, 2) for x in ds],
    "embed": [round(x, 2) for x in es],
    "load": os.getloadavg()[0],
}
print(json.dumps(out))
