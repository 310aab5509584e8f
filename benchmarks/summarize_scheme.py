"""Markdown summary of benchmarks/results/scheme.json (written by bench_scheme.py).

python benchmarks/summarize_scheme.py benchmarks/results/scheme.json > benchmarks/results/scheme.md
"""

from __future__ import annotations

import json
import sys

import numpy as np

PAPER_MRMS = {"bunny.obj": 1.3e-4, "horse.ply": 2.2e-4, "igea.ply": 5e-5, "fandisk.obj": 1.9e-4}


def main(path: str) -> None:
    d = json.loads(open(path).read())
    m = d["machine"]
    print("# Embedding and blind detection on the shared meshes\n")
    print(f"Machine: {m['nproc']} cores, {m['platform']}, Python {m['python']}, jax {m['jax']}. ")
    print(d.get("note", "") + "\n")
    print("Default `Params()` (K = 7, N_L = 5, N_H = 12, c = 0.01, t_min = 0.001).\n")
    print("| mesh | vertices | keys | D_L min / median | D_H min | max abs(D_L after similarity - D_L) "
          "| log10 Pfa_L | iterations | MRMS median (max) | paper MRMS | embed s cold / warm median "
          "| detect s |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for name, r in d["meshes"].items():
        ks = r["keys"]
        dl = np.array([k["d_low"] for k in ks])
        dh = np.array([k["d_high"] for k in ks])
        ds = np.array([k["d_low_similarity"] for k in ks])
        mr = np.array([k["mrms"] for k in ks])
        it = [k["iterations"] for k in ks]
        emb = [k["embed_s"] for k in ks]
        det = [k["detect_s"] for k in ks]
        lp = [k["log10_pfa_low"] for k in ks]
        warm = f"{np.median(emb[1:]):.1f}" if len(emb) > 1 else "-"
        print(
            f"| {name} | {r['n_vertices']} | {len(ks)} | {dl.min():.5f} / {np.median(dl):.5f} "
            f"| {dh.min():.5f} | {np.abs(ds - dl).max():.1e} | {max(lp):.1f} .. {min(lp):.1f} "
            f"| {min(it)}-{max(it)} | {np.median(mr):.2e} ({mr.max():.2e}) | {PAPER_MRMS[name]:.1e} "
            f"| {emb[0]:.1f} / {warm} | {np.median(det):.2f} |"
        )
    print("")
    for name, r in d["meshes"].items():
        if "code" in r:
            print(f"- {name}: {r['code']}")
    print("\n## Irreducible work (same run, seconds)\n")
    print(
        "| mesh | load | analyzer build | smoothing | heat precompute | K heat solves | bit-identical |"
    )
    print("|---|---|---|---|---|---|---|")
    for name, r in d["meshes"].items():
        ir = r["irreducible"]
        print(
            f"| {name} | {r['load_s']:.2f} | {ir['analyzer_build_s']:.2f} | {ir['smoothing_s']:.3f} "
            f"| {ir['heat_precompute_s']:.2f} | {ir['heat_solves_K_s']:.2f} | {r.get('bit_identical', '-')} |"
        )
    print("\n## H0: wrong keys and random watermark sequences\n")
    print(
        "Full wrong keys: each its own patch layout and watermark. Batch: random sequences against"
    )
    print(
        "the right key's patches on the marked mesh (the paper's protocol). Rates: the share above the"
    )
    print("detector's own threshold for the stated Pfa.\n")
    print(
        "| mesh | H0 | n | mean D_L | std | rate @ Pfa 1e-2 | rate @ Pfa 1e-3 | detections at 1e-9 |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for name, r in d["meshes"].items():
        for lab, key in (("wrong keys, marked", "h0_full_marked"),
                         ("wrong keys, unmarked", "h0_full_unmarked")):  # fmt: skip
            if key in r:
                h = r[key]
                print(
                    f"| {name} | {lab} | {h['n']} | {h['mean']:.4f} | {h['std']:.4f} "
                    f"| {h['rates']['0.01']:.4f} | {h['rates']['0.001']:.4f} "
                    f"| {h['false_detections_at_pfa_1e-9']} |"
                )
        if "h0_batch_marked" in r:
            b = r["h0_batch_marked"]
            print(
                f"| {name} | batch sequences | {b['n']} | {b['mean']:.4f} | {b['std']:.4f} "
                f"(stated {b['sigma_stated']:.4f}) | {b['rates']['0.01']['measured']:.5f} "
                f"| {b['rates']['0.001']['measured']:.5f} | - |"
            )


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "benchmarks/results/scheme.json")
