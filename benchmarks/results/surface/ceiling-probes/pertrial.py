import json, sys, numpy as np
att = ["A_similarity","B_noise_0.3","C_noise_0.7","D_noise_0.9","E_taubin_2","F_taubin_5","G_taubin_12","H_simplification_0.2","I_simplification_0.6","J_H+B","K_H+E"]
print("| run | MRMS med | " + " | ".join(a.split("_")[0] for a in att) + " |")
for run in sys.argv[1:]:
    rs = [json.loads(l) for l in open(f"benchmarks/results/tables/{run}/records.jsonl")]
    mr = np.median([r["mrms"] for r in rs if r["attack"] == "(embedding)" and r.get("mrms")])
    cells = []
    for a in att:
        v = [r["log10_pfa_low"] for r in rs if r["attack"] == a and r["role"] == "h1"]
        v = [x if x is not None else 0.0 for x in v]
        cells.append(f"{np.median(v):.0f} ({max(v):.0f})" if v else "-")
    print(f"| {run} | {mr:.2e} | " + " | ".join(cells) + " |")
