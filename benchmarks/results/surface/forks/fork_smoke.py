import sys, time, json, numpy as np, jaxmark
from jaxmark.scheme.watermark import _streams
from jaxmark.attacks.combined import paper_attacks
mesh, u0, keys, attacks = sys.argv[1], float(sys.argv[2]), [int(k) for k in sys.argv[3].split(",")], sys.argv[4].split(",")
F = int(sys.argv[5]) if len(sys.argv) > 5 else 3
tag = mesh.split(".")[0]
m = jaxmark.load_mesh(f"/work/shared/meshes/{mesh}")
p = jaxmark.Params(analysis="surface", strength=0.01, lattice_floor=u0, high_band=False)
pf = p.replace(layout_forks=F)
PA = paper_attacks(similarity=False)
for k in keys:
    st = _streams(f"jaxmark-evaluate/0/{tag}/{k}/0")
    w = jaxmark.embed(m, st, p)
    for name in ["none"] + attacks:
        if name == "none":
            mm = w
        else:
            fn, kw = PA[name]
            xv, fv = fn(np.array(w.vertices), w.faces, **kw, seed=1)
            mm = jaxmark.Mesh(xv, fv)
        t = time.time(); d0 = jaxmark.detect(mm, st, p); t0 = time.time() - t
        t = time.time(); d1 = jaxmark.detect(mm, st, pf); t1 = time.time() - t
        wr = jaxmark.detect(mm, f"wrong {k}", pf)
        print(json.dumps({"mesh": tag, "key": k, "attack": name, "D_L": round(d0.d_low, 4), "lp": round(d0.log10_pfa_low, 1),
                          "fork D_L": round(d1.d_low, 4), "fork lp": round(d1.log10_pfa_low, 1), "layouts": d1.n_layouts,
                          "t": round(t0, 2), "t fork": round(t1, 2), "wrong D_L": round(wr.d_low, 4), "wrong layouts": wr.n_layouts}), flush=True)
