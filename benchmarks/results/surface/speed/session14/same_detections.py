import sys, time, numpy as np, jaxmark
from jaxmark.mesh.zoo import zoo_mesh
out = {}
p = jaxmark.Params(analysis="surface")
meshes = {"bunny": jaxmark.load_mesh("/work/shared/meshes/bunny.obj"), "fandisk": jaxmark.load_mesh("/work/shared/meshes/fandisk.obj")}
for z in ("torus", "tube", "plate", "components", "coarse"):
    meshes[z] = jaxmark.Mesh(*zoo_mesh(z))
ts = {}
for name, m in meshes.items():
    jaxmark.detect(m, "warm", p)
    tt = []
    for i in range(3):
        t = time.perf_counter(); d = jaxmark.detect(m, f"bench key {i}", p); tt.append(time.perf_counter() - t)
        out[f"{name}-{i}"] = np.array([d.d_low, d.d_high])
    ts[name] = np.median(tt)
    print(name, "detect median", round(ts[name], 3), [round(float(out[f'{name}-{i}'][0]), 6) for i in range(3)], flush=True)
np.savez(sys.argv[1], **out)
