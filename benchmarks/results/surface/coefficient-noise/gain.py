# Run from the repository root: python benchmarks/results/surface/coefficient-noise/gain.py bunny,fandisk,torus E_taubin_2
"""Is the Taubin (and noise) loss of the surface analysis a per-(patch, degree) gain?"""
import sys, numpy as np
import jaxmark
from jaxmark.attacks import PAPER_ATTACKS
from jaxmark.mesh.zoo import zoo_mesh
from jaxmark.scheme.surface import SurfaceAnalyzer
from jaxmark.scheme.embedder import watermarks, ratios
from jaxmark.spheroidal.legendre import degrees_orders
sys.path.insert(0, "benchmarks"); from bench_surface import load
names = sys.argv[1].split(","); attack_name = sys.argv[2]; c = float(sys.argv[3]) if len(sys.argv) > 3 else 0.01
p = jaxmark.Params(analysis="surface", strength=c)
dn, dm = degrees_orders(p.n_high)
for name in names:
    v, f = load(name)
    for key in ["bench key 0", "bench key 1"]:
        marked = jaxmark.embed(jaxmark.Mesh(vertices=v, faces=f), key, p)
        fn, kw = PAPER_ATTACKS[attack_name]
        va, fa = fn(np.asarray(marked.vertices), np.asarray(marked.faces), **kw, seed=1)
        st = jaxmark.key_streams(key)
        an = SurfaceAnalyzer(len(marked.vertices), marked.faces, p)
        a0 = an.analyze(np.asarray(marked.vertices)[an.vertices], st, with_maps=False)
        an2 = SurfaceAnalyzer(len(va), fa, p)
        a1 = an2.analyze(va[an2.vertices], st, require_all=False, with_maps=False)
        w = watermarks(st, p)
        d_att = float(ratios(a1.coeffs, w[a1.patch_ids], p).d_low)
        common = [j for j in a0.patch_ids if j in set(a1.patch_ids)]
        i0 = [list(a0.patch_ids).index(j) for j in common]; i1 = [list(a1.patch_ids).index(j) for j in common]
        c0, c1 = a0.coeffs[i0], a1.coeffs[i1]
        big = np.abs(c0) > 10 * p.t_min
        lr = np.where(big, np.log(np.abs(c1) / np.maximum(np.abs(c0), 1e-300)), np.nan)
        # per patch-degree median gain, and spread within
        fixed_pd = c1.copy(); fixed_p = c1.copy(); spreads = []; gains = []
        for k in range(len(common)):
            gp = np.nanmedian(lr[k, dn <= p.n_low])
            fixed_p[k] = c1[k] / np.exp(gp)
            for n in range(1, p.n_high + 1):
                sel = (dn == n) & big[k]
                if sel.sum() >= 2:
                    g = np.median(lr[k, sel]); gains.append((n, g)); spreads.append(np.median(np.abs(lr[k, sel] - g)))
                    fixed_pd[k, dn == n] = c1[k, dn == n] / np.exp(g)
        wk = w[np.array(common)]
        d_common = float(ratios(c1, wk, p).d_low)
        d_p = float(ratios(fixed_p, wk, p).d_low); d_pd = float(ratios(fixed_pd, wk, p).d_low)
        gains = np.array(gains)
        per_deg = {int(n): float(np.mean(gains[gains[:, 0] == n, 1])) for n in range(1, p.n_high + 1) if (gains[:, 0] == n).any()}
        print(f"{name} {key} {attack_name}: D_L {d_att:.3f} (kept {len(common)}/{len(a0.patch_ids)}: {d_common:.3f}); "
              f"oracle gain per patch {d_p:.3f}, per patch-degree {d_pd:.3f}; |log ratio| median {np.nanmedian(np.abs(lr)):.4f}, "
              f"within-degree spread {np.median(spreads):.4f}, lattice half-cell {np.log((1+c)/(1-c))/2:.4f}")
        print("   mean log gain by degree:", {k: round(v_, 4) for k, v_ in per_deg.items()})
