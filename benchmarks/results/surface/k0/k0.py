"""Probe: charts with the patch curvature k held at 0 (orthographic projection on the
tangent plane), at embedding and detection alike: D_L under attacks, MRMS."""
import sys, json, numpy as np, jaxmark
import jaxmark.scheme.surface.layout as L
import jaxmark.scheme.surface.frame_derivative as FD
import jax.numpy as jnp
MODE = sys.argv[5] if len(sys.argv) > 5 else "k0"
if MODE == "k0":
    L.paraboloid_curvature = lambda w, t2, h: 0.0 * (w @ h)
    FD.paraboloid_curvature = lambda w, t2, h: 0.0 * (w @ h)
from jaxmark.scheme.watermark import _streams
from jaxmark.attacks.combined import paper_attacks
from jaxmark.metrics import mrms
mesh, u0, keys = sys.argv[1], float(sys.argv[2]), [int(k) for k in sys.argv[3].split(",")]
attacks = sys.argv[4].split(",")
tag = mesh.split(".")[0]
m = jaxmark.load_mesh(f"/work/shared/meshes/{mesh}") if "/" not in mesh else jaxmark.load_mesh(mesh)
p = jaxmark.Params(analysis="surface", strength=0.01, lattice_floor=u0, high_band=False)
PA = paper_attacks(similarity=False)
for k in keys:
    st = _streams(f"jaxmark-evaluate/0/{tag}/{k}/0")
    w, tr = jaxmark.embed(m, st, p, return_trace=True)
    rec = {"mode": MODE, "mesh": tag, "key": k, "iters": len(tr.d_low),
           "mrms": float("%.3g" % mrms(m.vertices, m.faces, w.vertices, w.faces))}
    for name in attacks:
        fn, kw = PA[name]
        xv, fv = fn(np.array(w.vertices), w.faces, **kw, seed=1)
        d = jaxmark.detect(jaxmark.Mesh(xv, fv), st, p)
        rec[name] = round(float(d.d_low), 4)
    print(json.dumps(rec), flush=True)
