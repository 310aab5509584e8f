# Run from the repository root: python benchmarks/results/surface/coefficient-noise/weights.py bunny,fandisk,torus B_noise_0.3,E_taubin_2
"""log10 Pfa of D_L under attack with weights |u'|^p (p = 1 is the paper's)."""
import sys, numpy as np, jax.numpy as jnp
import jaxmark
from jaxmark.attacks import PAPER_ATTACKS
from jaxmark.scheme.detection_ratio import _residual_ratio
from jaxmark.scheme.bands import band_masks
from jaxmark.scheme.tail import log_tail_saddlepoint
from jaxmark.scheme.embedder import watermarks, strengths
sys.path.insert(0, "benchmarks"); from bench_surface import load
names = sys.argv[1].split(","); attacks = sys.argv[2].split(","); analysis = sys.argv[3] if len(sys.argv) > 3 else "surface"
p = jaxmark.Params(analysis=analysis)
POW = (0.0, 1.0, 2.0, 3.0)
low, _ = band_masks(p.n_high, p.n_low, p.n_high)
idx = np.nonzero(low)[0]
cvec = strengths(p)
def stats(coeffs, w):
    ratio, _, _, inl = _residual_ratio(coeffs, w, cvec, p.t_min)
    a = np.abs(coeffs)[:, idx]; r = np.asarray(ratio)[:, idx]; sel = np.asarray(inl)[:, idx]
    out = []
    for pw in POW:
        aw = a ** pw
        d = 1.0 - (aw * r)[sel].sum() / aw[sel].sum()
        lp = float(log_tail_saddlepoint(jnp.asarray(d), jnp.asarray(aw), jnp.asarray(sel), jnp.asarray(np.broadcast_to(cvec[idx], a.shape)))) / np.log(10)
        out.append((d, lp))
    return out
for name in names:
    v, f = load(name)
    for key in ["bench key 0", "bench key 1"]:
        marked = jaxmark.embed(jaxmark.Mesh(vertices=v, faces=f), key, p)
        st = jaxmark.key_streams(key); W = watermarks(st, p)
        Cls = jaxmark.scheme.surface.SurfaceAnalyzer if analysis == "surface" else jaxmark.scheme.analysis.Analyzer
        for att in attacks:
            fn, kw = PAPER_ATTACKS[att]
            va, fa = fn(np.asarray(marked.vertices), np.asarray(marked.faces), **kw, seed=1)
            an = Cls(len(va), fa, p)
            a1 = an.analyze(va[an.vertices], st, require_all=False, with_maps=False)
            s = stats(a1.coeffs, W[a1.patch_ids])
            # H0: 5 wrong keys on the attacked mesh
            h0 = []
            for i in range(5):
                ws = jaxmark.key_streams(f"wrong {i}")
                try:
                    b = an.analyze(va[an.vertices], ws, require_all=False, with_maps=False)
                    h0.append(stats(b.coeffs, watermarks(ws, p)[b.patch_ids]))
                except Exception:
                    pass
            h0 = np.array(h0)  # (n, POW, 2)
            print(f"{name} {key} {att}: " + "  ".join(
                f"p={pw:g}: D {d:.3f} log10Pfa {lp:.1f} (H0 D {h0[:, i, 0].mean():.3f}, min lp {h0[:, i, 1].min():.1f})"
                for i, (pw, (d, lp)) in enumerate(zip(POW, s))), flush=True)
