"""Embeddings with the embedder's derivative maps on rule R (7, 3 or 1 points a face;
``quadrature.JET_RULES``), set through the analysis module's ``JET_RULE``: iterations,
warm time, MRMS, D_L, one JSON line an embedding.

    python benchmarks/results/surface/speed/session22/jet_rule.py R MESH,MESH,...
"""
import json, os, sys, time
from pathlib import Path
sys.path.insert(0, str(Path(__file__).resolve().parents[4]))
import numpy as np, jaxmark
from bench_surface import load
from jaxmark.scheme.surface import analysis as A
from jaxmark.metrics import mrms
rule = int(sys.argv[1])
A.JET_RULE = rule
p = jaxmark.Params(analysis="surface")
for name in sys.argv[2].split(","):
    v, f = load(name); mesh = jaxmark.Mesh(vertices=v, faces=f)
    jaxmark.embed(mesh, "warm", p)
    for key in ["bench key 0", "bench key 1", "bench key 2"]:
        t = time.perf_counter()
        try:
            mk, tr = jaxmark.embed(mesh, key, p, return_trace=True)
        except Exception as e:
            print(json.dumps(dict(rule=rule, mesh=name, key=key, error=str(e)[:100])), flush=True); continue
        dt = time.perf_counter() - t
        d = jaxmark.detect(mk, key, p)
        print(json.dumps(dict(rule=rule, mesh=name, key=key, embed_s=round(dt, 2), it=len(tr.d_low) - 1,
              mrms=float(mrms(v, f, np.asarray(mk.vertices), f)), d_low=float(d.d_low),
              load=round(os.getloadavg()[0], 2))), flush=True)
