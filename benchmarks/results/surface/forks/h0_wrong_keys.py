"""Calibration of the forked detection's stated Pfa: N wrong keys on a marked zoo mesh and
on the unmarked one, with Params(layout_forks=F); the share of stated Pfa at or below
1e-1, 1e-2, 1e-3 against the same (expected at most that, the union bound being
conservative), and the same keys with one layout."""
import json, sys, time, os
import numpy as np, jaxmark
from jaxmark.mesh.zoo import zoo_mesh
name, n, F = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
v, f = zoo_mesh(name)
mesh = jaxmark.Mesh(vertices=v, faces=f)
p = jaxmark.Params(analysis="surface")
pf = p.replace(layout_forks=F)
marked = jaxmark.embed(mesh, "bench key 0", p)
t0 = time.time()
rows = []
for i in range(n):
    target = marked if i % 2 == 0 else mesh
    d1 = jaxmark.detect(target, f"h0 wrong key {i}", p)
    dF = jaxmark.detect(target, f"h0 wrong key {i}", pf)
    rows.append((d1.log10_pfa_low, dF.log10_pfa_low, d1.d_low, dF.d_low, dF.n_layouts))
r = np.array(rows, dtype=float)
out = {"mesh": name, "n": n, "layout_forks": F, "seconds": round(time.time() - t0, 1),
       "load_average": os.getloadavg(),
       "mean D_L one layout": float(np.nanmean(r[:, 2])), "mean D_L forked": float(np.nanmean(r[:, 3])),
       "sd D_L one layout": float(np.nanstd(r[:, 2])), "sd D_L forked": float(np.nanstd(r[:, 3])),
       "mean layouts": float(np.mean(r[:, 4]))}
for lvl in (1e-1, 1e-2, 1e-3):
    out[f"share <= {lvl:g} one layout"] = float(np.mean(r[:, 0] <= np.log10(lvl)))
    out[f"share <= {lvl:g} forked"] = float(np.mean(r[:, 1] <= np.log10(lvl)))
print(json.dumps(out))
