import os, sys, json, numpy as np, jaxmark
from jaxmark.mesh.zoo import zoo_mesh
from jaxmark.scheme.watermark import analyzer_for, _streams
from jaxmark.spheroidal.legendre import degrees_orders
SH = os.environ.get("JAXMARK_SHARED", "../shared/meshes") + "/"
def load(name):
    if name in ("fandisk","bunny"): m = jaxmark.load_mesh(SH+name+".obj"); return np.asarray(m.vertices), np.asarray(m.faces)
    if name in ("horse","igea"): m = jaxmark.load_mesh(SH+name+".ply"); return np.asarray(m.vertices), np.asarray(m.faces)
    return zoo_mesh(name)
p = jaxmark.Params(analysis="surface")
deg = degrees_orders(p.n_high)[0]
out = []
for name in sys.argv[2:]:
    v, f = load(name)
    an = analyzer_for(len(v), f, p)
    x = v[an.vertices]
    pr = an.prepare(x)
    rows = an.rows
    low = deg[rows] <= p.n_low
    for k in range(int(sys.argv[1])):
        try:
            a = an.analyze(x, _streams(f"bench key {k}"), prepared=pr, with_maps=False)
        except Exception as e:
            print(name, k, e); continue
        c = a.coeffs[:, rows]
        for j in range(len(a.patch_ids)):
            out.append(dict(mesh=name, key=k, patch=int(a.patch_ids[j]), r=float(a.radii[j]),
                            low=float(np.sqrt(np.mean(c[j, low]**2))), all=float(np.sqrt(np.mean(c[j]**2)))))
    rs = [o for o in out if o["mesh"] == name]
    lows = np.array([o["low"] for o in rs])
    print(f"{name:11s} patches {len(rs)} low-rms pct 10/50/90/max {np.percentile(lows,10):.1e} {np.median(lows):.1e} {np.percentile(lows,90):.1e} {lows.max():.1e}", flush=True)
json.dump(out, open(f"relief-{sys.argv[2]}.json","w"))
