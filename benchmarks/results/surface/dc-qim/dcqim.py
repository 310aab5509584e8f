"""Diagnostic (issue 15): distortion-compensated embedding on the pseudo-multiplicative
lattice, simulated on real coefficients and real attack perturbations.

    python benchmarks/results/surface/dc-qim/dcqim.py fandisk,bunny \
        none,B_noise_0.3,C_noise_0.7,E_taubin_2

For each mesh and key: the ORIGINAL mesh's coefficients u (surface analysis), and the
perturbation d = x1 - x0 that the attack makes on the coefficients of the really marked
mesh (x0 marked, x1 attacked; patches matched by candidate id). A scheme with strength c
and compensation alpha targets the lattice of strength c / alpha and moves each coefficient
only alpha of the way: y = u + alpha (T_{c/alpha}(u) - u) + d. Its embedding energy per
coefficient is alpha^2 (c / alpha)^2 |u|^2 / 3, the same as the plain lattice's (alpha = 1),
so the rows compare at equal coefficient distortion (not re-measured as MRMS). Printed:
D_L and log10 Pfa of the detector at strength c / alpha.
"""

import sys

import numpy as np

import jaxmark
from jaxmark.attacks import find_attack
from jaxmark.scheme.embedder import ratios, strengths, watermarks
from jaxmark.scheme.lattice import embed_coefficients
from jaxmark.scheme.surface import SurfaceAnalyzer

sys.path.insert(0, "benchmarks")
from bench_surface import load  # noqa: E402

names, attacks = sys.argv[1].split(","), sys.argv[2].split(",")
alphas = [1.0, 0.8, 0.65, 0.5]
p = jaxmark.Params(analysis="surface")
for name in names:
    v, f = load(name)
    for key in ["bench key 0", "bench key 1"]:
        st = jaxmark.key_streams(key)
        an = SurfaceAnalyzer(len(v), f, p)
        a_u = an.analyze(v[an.vertices], st, with_maps=False)
        marked = jaxmark.embed(jaxmark.Mesh(vertices=v, faces=f), key, p)
        vm, fm = np.asarray(marked.vertices), np.asarray(marked.faces)
        an_m = SurfaceAnalyzer(len(vm), fm, p)
        a0 = an_m.analyze(vm[an_m.vertices], st, with_maps=False)
        for att in attacks:
            if att == "none":
                a1 = a0
            else:
                fn, kw = find_attack(att)
                va, fa = fn(vm, fm, **kw, seed=1)
                an2 = SurfaceAnalyzer(len(va), fa, p)
                a1 = an2.analyze(va[an2.vertices], st, require_all=False, with_maps=False)
            ids = [j for j in a_u.patch_ids if j in set(a0.patch_ids) and j in set(a1.patch_ids)]
            iu = [list(a_u.patch_ids).index(j) for j in ids]
            i0 = [list(a0.patch_ids).index(j) for j in ids]
            i1 = [list(a1.patch_ids).index(j) for j in ids]
            u, d = a_u.coeffs[iu], a1.coeffs[i1] - a0.coeffs[i0]
            w = watermarks(st, p)[np.array(ids)]
            out = [f"{name} {key[-1]} {att} ({len(ids)} patches)"]
            for alpha in alphas:
                pa = p.replace(strength=p.strength / alpha)
                t, moved = (np.asarray(x) for x in embed_coefficients(u, w, strengths(pa), p.t_min))
                target = np.where(moved, t, u)
                y = u + alpha * (target - u) + d
                s = ratios(y, w, pa)
                out.append(f"a={alpha}: D {float(s.d_low):.3f} lp {float(s.log10_pfa_low):.1f}")
            print("; ".join(out), flush=True)
