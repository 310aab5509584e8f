# Run from the repository root: python benchmarks/results/surface/coefficient-noise/uniform_lattice.py bunny,fandisk,torus B_noise_0.3,E_taubin_2
"""Simulate a uniform (additive) dithered lattice at equal coefficient energy, with the
perturbations a real attack makes on the surface analysis' coefficients."""
import sys, numpy as np, jax.numpy as jnp
import jaxmark
from jaxmark.attacks import PAPER_ATTACKS
from jaxmark.scheme.surface import SurfaceAnalyzer
from jaxmark.scheme.embedder import watermarks, ratios, strengths
from jaxmark.scheme.bands import band_masks
from jaxmark.scheme.tail import log_tail_saddlepoint
from jaxmark.spheroidal.legendre import degrees_orders
sys.path.insert(0, "benchmarks"); from bench_surface import load
names = sys.argv[1].split(","); attacks = sys.argv[2].split(",")
p = jaxmark.Params(analysis="surface")
c = p.strength
dn, _ = degrees_orders(p.n_high)
def lp_uniform(d, n):
    return float(log_tail_saddlepoint(jnp.asarray(d), jnp.ones(n), jnp.ones(n, bool), jnp.full(n, 1e-9))) / np.log(10)
def wrap(x, step):
    return x - step * np.round(x / step)
for name in names:
    v, f = load(name)
    for key in ["bench key 0", "bench key 1"]:
        marked = jaxmark.embed(jaxmark.Mesh(vertices=v, faces=f), key, p)
        st = jaxmark.key_streams(key); W = watermarks(st, p)
        an = SurfaceAnalyzer(len(marked.vertices), marked.faces, p)
        a0 = an.analyze(np.asarray(marked.vertices)[an.vertices], st, with_maps=False)
        for att in attacks:
            fn, kw = PAPER_ATTACKS[att]
            va, fa = fn(np.asarray(marked.vertices), np.asarray(marked.faces), **kw, seed=1)
            an2 = SurfaceAnalyzer(len(va), fa, p)
            a1 = an2.analyze(va[an2.vertices], st, require_all=False, with_maps=False)
            common = [j for j in a0.patch_ids if j in set(a1.patch_ids)]
            i0 = [list(a0.patch_ids).index(j) for j in common]; i1 = [list(a1.patch_ids).index(j) for j in common]
            x0, x1 = a0.coeffs[i0], a1.coeffs[i1]
            st_m = ratios(x1, W[np.array(common)], p)
            low = (dn >= 1) & (dn <= p.n_low)
            rows = np.zeros(x0.shape[1], bool); rows[an.rows] = True
            sel_moved = (np.abs(x0) >= p.t_min) & low & rows
            sel_all = np.broadcast_to(low & rows, x0.shape)
            delta = x1 - x0
            out = [f"{name} {key[-1]} {att}: kept {len(common)}/7, mult D {float(st_m.d_low):.3f} log10Pfa {float(st_m.log10_pfa_low):.1f} (n {int(st_m.n_low_used)})"]
            for tag, sel in (("uniform/same set", sel_moved), ("uniform/all", sel_all)):
                energy = (c * np.abs(x0[sel_moved])) ** 2  # multiplicative half-cell^2 per moved coefficient
                half = np.sqrt(energy.sum() / sel.sum())
                step = 2 * half
                vv = 1 - 2 * np.abs(wrap(delta[sel], step)) / step
                d = vv.mean()
                out.append(f"{tag}: D {d:.3f} log10Pfa {lp_uniform(d, int(sel.sum())):.1f} (n {int(sel.sum())}, half-cell {half / p.t_min:.2f} t_min)")
            print("; ".join(out), flush=True)
