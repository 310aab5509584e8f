import numpy as np, jaxmark, time
from jaxmark.mesh.zoo import zoo_mesh
p = jaxmark.Params(analysis="surface")
out = []
m = jaxmark.load_mesh(str(__import__("pathlib").Path(__file__).resolve().parents[6] / "shared" / "meshes" / "bunny.obj"))
for k in range(3):
    d = jaxmark.detect(m, f"bench key {k}", p); out.append((d.d_low, d.d_high))
for name in ("torus", "coarse", "capsule"):
    v, f = zoo_mesh(name)
    for k in range(2):
        d = jaxmark.detect(jaxmark.Mesh(vertices=v, faces=f), f"bench key {k}", p); out.append((d.d_low, d.d_high))
ts = []
for k in range(5):
    t = time.perf_counter(); jaxmark.detect(m, f"bench key {k}", p); ts.append(time.perf_counter() - t)
print(repr(out)); print("bunny detect s", np.round(ts, 3))
