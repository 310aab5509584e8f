"""Odd inputs through embed/detect (both analyses): works, or a clear one-line error."""
import sys, traceback
import numpy as np, jaxmark, trimesh
from jaxmark.mesh.zoo import zoo_mesh
def case(name, v, f):
    for an in ("smoothed", "surface"):
        p = jaxmark.Params(analysis=an)
        try:
            mk = jaxmark.embed(jaxmark.Mesh(vertices=v, faces=f), "odd key", p)
            d = jaxmark.detect(mk, "odd key", p)
            print(f"{name:28s} {an:8s} OK D_L={d.d_low:.4f} moved={np.abs(np.asarray(mk.vertices)-v).max():.2e}")
        except Exception as e:
            msg = str(e).splitlines()[0] if str(e) else repr(e)
            print(f"{name:28s} {an:8s} {type(e).__name__}: {msg[:150]}")
v, f = zoo_mesh("torus")
v = np.asarray(v, float); f = np.asarray(f)
# degenerate faces: collapse some faces' vertex to another (zero area) by adding duplicated-vertex faces
f2 = np.concatenate([f, np.stack([f[:50, 0], f[:50, 0], f[:50, 1]], 1)])
case("torus + 50 degenerate faces", v, f2)
# unreferenced vertices
case("torus + 100 unreferenced", np.concatenate([v, np.random.default_rng(0).normal(size=(100, 3))]), f)
# duplicated vertices (unwelded copy)
tm = trimesh.Trimesh(v, f, process=False)
vv = v[f].reshape(-1, 3); ff = np.arange(len(vv)).reshape(-1, 3)
case("torus unwelded (soup)", vv, ff)
# non-manifold: add a fin sharing an edge
e = f[0]; fin_v = np.concatenate([v, [v[e[0]] + [0, 0, 0.5]]]); fin_f = np.concatenate([f, [[e[0], e[1], len(v)]]])
case("torus + non-manifold fin", fin_v, fin_f)
# tiny: tetrahedron
tet = trimesh.creation.box()
case("box (12 faces)", np.asarray(tet.vertices), np.asarray(tet.faces))
ico = trimesh.creation.icosphere(subdivisions=2)
case("icosphere 162 v", np.asarray(ico.vertices), np.asarray(ico.faces))
# NaN
vn = v.copy(); vn[3] = np.nan
case("torus with a NaN vertex", vn, f)
# flipped orientation of half the faces
fl = f.copy(); fl[::2] = fl[::2, ::-1]
case("torus, half faces flipped", v, fl)
# huge scale / offset
case("torus scaled 1e6 offset 1e7", v * 1e6 + 1e7, f)
