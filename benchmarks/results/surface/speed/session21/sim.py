import json, collections
S = 5
def sim(seq, policy, B=16):
    # candidates in order of first appearance; scale index from radius order per candidate
    cands = []; rad = collections.defaultdict(list)
    req = []
    for r, out, pt in seq:
        pt = tuple(pt)
        if pt not in rad: cands.append(pt)
        rad[pt].append(r)
        req.append((cands.index(pt), len(rad[pt]) - 1))
    # approximate: the universe of pairs = all 5 scales of the candidates seen (+ the 30 next unseen)
    n = len(cands) + 30
    order = [(j, k) for j in range(n) for k in range(S)]
    done = set(); calls = 0; computed = 0
    for (j, k) in req:
        if (j, k) in done: continue
        calls += 1
        if policy == "current":
            i = order.index((j, k)); rows = [p for p in order[i:] if p not in done][:B]
        elif policy == "first":  # this pair, the rest of its candidate's scales up to 2, then scale 0 of later candidates
            rows = [(j, k)] + [(j, kk) for kk in range(k + 1, min(S, k + 2))] + [(jj, 0) for jj in range(j + 1, n)]
            rows = [p for p in rows if p not in done][:B]
        elif policy == "one":
            rows = [(j, k)]
        done.update(rows); computed += len(rows)
    return calls, computed, len(req)
rows = [json.loads(l) for l in open("trace.jsonl")]
for pol, B in [("current", 16), ("current", 8), ("first", 16), ("first", 8), ("first", 12), ("one", 1)]:
    tot = collections.defaultdict(lambda: [0, 0, 0])
    for r in rows:
        c, m, u = sim(r["seq"], pol, B)
        t = tot[r["mesh"]]; t[0] += c; t[1] += max(B, 1) * c if pol != "one" else m; t[2] += u
    print(pol, B, {k: v for k, v in tot.items()})
# outcomes by scale
out = collections.Counter()
for r in rows:
    seen = collections.defaultdict(int)
    for rad, o, pt in r["seq"]:
        k = seen[tuple(pt)]; seen[tuple(pt)] += 1
        out[(k, o)] += 1
for k in sorted(out): print(k, out[k])
