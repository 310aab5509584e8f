import sys, time, numpy as np, jaxmark
sys.path.insert(0, "/work/p18")
import foldsmooth as FS
from jaxmark.scheme.watermark import _streams
from jaxmark.attacks.combined import paper_attacks
from jaxmark.metrics import mrms
mesh, key, c, u0, mode = sys.argv[1], sys.argv[2], float(sys.argv[3]), float(sys.argv[4]), sys.argv[5]
attacks = sys.argv[6].split(",") if len(sys.argv) > 6 else ["B_noise_0.3:1", "B_noise_0.3:2", "C_noise_0.7:1", "E_taubin_2:1", "H_simplification_0.2:1", "I_simplification_0.6:1", "J_H+B:1"]
FS.MODE = mode
m = jaxmark.load_mesh(f"/work/shared/meshes/{mesh}")
p = jaxmark.Params(analysis="surface", strength=c, lattice_floor=u0, high_band=False)
st = _streams(key)
t = time.time()
w, tr = jaxmark.embed(m, st, p, return_trace=True)
print(mode, key, "embed", round(time.time() - t, 1), "s; iterations", len(tr.d_low),
      "MRMS %.3g" % mrms(m.vertices, m.faces, w.vertices, w.faces), flush=True)
FS.log.clear()
d = jaxmark.detect(w, st, p)
print("  none D_L %.4f log10Pfa %.1f  folds(radius, old, new) %s" % (d.d_low, d.log10_pfa_low, FS.log[:14]), flush=True)
PA = paper_attacks(similarity=False)
for a in attacks:
    name, seed = a.split(":")
    fn, kw = PA[name]
    xv, fv = fn(np.array(w.vertices), w.faces, **kw, seed=int(seed))
    FS.log.clear()
    d = jaxmark.detect(jaxmark.Mesh(xv, fv), st, p)
    print("  %s D_L %.4f log10Pfa %.1f n=%d folds %s" % (a, d.d_low, d.log10_pfa_low, d.n_patches, FS.log[:10]), flush=True)
