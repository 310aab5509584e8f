"""Session 17 review: the embed rule's targets and moved masks on random coefficients for four
lattice configurations (ceiling; floor + ceiling; floor; the paper's), saved to an .npz, so that
two versions of the code can be compared bit for bit:

    python benchmarks/results/surface/ceiling-probes/rule_check.py before.npz   # at 0deb12a
    python benchmarks/results/surface/ceiling-probes/rule_check.py after.npz    # at 6366308
"""
import numpy as np, jaxmark, sys
from jaxmark.scheme import companding as cp
from jaxmark.scheme.embedder import strengths
from jaxmark.scheme.keys import watermark_mask
used = watermark_mask(12); rng = np.random.default_rng(0)
u = np.zeros((6, len(used))); u[:, used] = 10 ** rng.uniform(-5, -1, (6, used.sum())) * rng.choice([-1, 1], (6, used.sum()))
w = rng.uniform(-1, 1, u.shape)
out = []
for kw in ({"lattice_ceiling": 0.01}, {"lattice_floor": 0.004, "lattice_ceiling": 0.01}, {"lattice_floor": 0.02}, {}):
    p = jaxmark.Params(strength=0.02, **kw)
    t, m = cp.embed_rule(u, w, strengths(p), p)
    out += [np.asarray(t), np.asarray(m)]
np.savez(sys.argv[1], *out)
