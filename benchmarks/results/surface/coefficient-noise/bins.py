# Run from the repository root: python benchmarks/results/surface/coefficient-noise/bins.py bunny,torus,fandisk E_taubin_2
import sys, numpy as np
import jaxmark
from jaxmark.attacks import PAPER_ATTACKS
from jaxmark.scheme.surface import SurfaceAnalyzer
from jaxmark.scheme.embedder import watermarks, ratios
sys.path.insert(0, "benchmarks"); from bench_surface import load
names = sys.argv[1].split(","); attack_name = sys.argv[2]
p = jaxmark.Params(analysis="surface")
L = np.log((1 + p.strength) / (1 - p.strength))
edges = [1, 2, 4, 10, 30, 1e9]
for name in names:
    v, f = load(name)
    acc = {k: [] for k in range(len(edges) - 1)}
    for key in ["bench key 0", "bench key 1"]:
        marked = jaxmark.embed(jaxmark.Mesh(vertices=v, faces=f), key, p)
        fn, kw = PAPER_ATTACKS[attack_name]
        va, fa = fn(np.asarray(marked.vertices), np.asarray(marked.faces), **kw, seed=1)
        st = jaxmark.key_streams(key)
        an = SurfaceAnalyzer(len(marked.vertices), marked.faces, p)
        a0 = an.analyze(np.asarray(marked.vertices)[an.vertices], st, with_maps=False)
        an2 = SurfaceAnalyzer(len(va), fa, p)
        a1 = an2.analyze(va[an2.vertices], st, require_all=False, with_maps=False)
        common = [j for j in a0.patch_ids if j in set(a1.patch_ids)]
        i0 = [list(a0.patch_ids).index(j) for j in common]; i1 = [list(a1.patch_ids).index(j) for j in common]
        c0, c1 = a0.coeffs[i0][:, an.rows], a1.coeffs[i1][:, an.rows]
        m = np.abs(c0) / p.t_min
        dv = np.abs(np.log(np.abs(c1) / np.abs(c0))) / L  # cells moved
        dabs = np.abs(c1 - c0) / p.t_min
        for b in range(len(edges) - 1):
            sel = (m >= edges[b]) & (m < edges[b + 1])
            acc[b].append((np.abs(c0[sel]).sum(), np.abs(c0[m >= 1]).sum(), dv[sel], dabs[sel]))
    print(f"{name} {attack_name}: |coef|/t_min bin: weight share, n, median cells moved, share moved > 0.5 cell, median |d coef|/t_min")
    for b in range(len(edges) - 1):
        w = sum(x[0] for x in acc[b]); tot = sum(x[1] for x in acc[b])
        dv = np.concatenate([x[2] for x in acc[b]]); da = np.concatenate([x[3] for x in acc[b]])
        if len(dv):
            print(f"   [{edges[b]}, {edges[b+1]}): {w/tot:.2f}, {len(dv)}, {np.median(dv):.3f}, {np.mean(dv > 0.5):.2f}, {np.median(da):.3f}")
