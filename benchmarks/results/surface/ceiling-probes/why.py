import sys, collections, numpy as np, jaxmark
from jaxmark.mesh.zoo import zoo_mesh
from jaxmark.scheme.watermark import analyzer_for, _streams
import jaxmark.scheme.surface.analysis as SA
from jaxmark.scheme.surface import charts
name, key = sys.argv[1], sys.argv[2]
v, f = zoo_mesh(name)
p = jaxmark.Params(analysis="surface")
an = analyzer_for(len(v), f, p)
cnt = collections.Counter()
orig_pf, orig_faces = SA.place_frame, SA.patch_faces
def pf(*a, **k):
    r = orig_pf(*a, **k)
    cnt[r if isinstance(r, str) else "frame"] += 1
    return r
def pfa(*a, **k):
    r = orig_faces(*a, **k)
    cnt["fold/faces None" if r[0] is None else "accepted"] += 1
    return r
SA.place_frame, SA.patch_faces = pf, pfa
try:
    a = an.analyze(v[an.vertices], _streams(f"bench key {key}"), require_all=False, with_maps=False)
    print("placed", len(a.patch_ids), a.patch_ids, np.round(a.radii,3))
except Exception as e: print(e)
print(cnt)
