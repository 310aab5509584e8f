"""Where the surface analysis loses Taubin smoothing on open meshes: the boundary.

    python benchmarks/results/surface/open-boundary-taubin/taubin_boundary.py

Part 1: D_L after Taubin 2 (lambda 0.6, k_PB 0.1, no similarity) with every vertex moving
(the preset's default) and with the boundary vertices held, on meshes marked with
``Params(analysis="surface")`` and "bench key 0". Part 2: how far the volume frame moves
under the same two attacks (rotation in degrees, centroid shift and relative scale change
in normalized units).
"""

import numpy as np

import jaxmark
from jaxmark.attacks.smoothing import taubin_smoothing
from jaxmark.mesh.volume import volume_frame
from jaxmark.mesh.zoo import zoo_mesh

SHARED = "/work/shared/meshes"


def mesh(name):
    if name == "fandisk":
        m = jaxmark.load_mesh(f"{SHARED}/fandisk.obj")
        return np.asarray(m.vertices), np.asarray(m.faces)
    return zoo_mesh(name)


def angle(a, b):
    return np.degrees(np.arccos(np.clip((np.trace(b @ a.T) - 1) / 2, -1, 1)))


p = jaxmark.Params(analysis="surface")
for name in ["plate", "tube", "hemisphere", "fandisk"]:
    v, f = mesh(name)
    marked = jaxmark.embed(jaxmark.Mesh(vertices=v, faces=f), "bench key 0", p)
    row = [name]
    for keep in (False, True):
        v2, _ = taubin_smoothing(marked.vertices, marked.faces, iterations=2, keep_boundary=keep)
        row.append(jaxmark.detect(jaxmark.Mesh(vertices=v2, faces=f), "bench key 0", p).d_low)
    a = volume_frame(v, f)
    for keep in (False, True):
        b = volume_frame(taubin_smoothing(v, f, iterations=2, keep_boundary=keep)[0], f)
        row += [angle(a.rotation, b.rotation), np.linalg.norm(b.centroid - a.centroid) * a.scale,
                b.scale / a.scale - 1]  # fmt: skip
    d_free, d_held, *fr = row[1:]
    print(
        f"{name}: D_L free {d_free:.3f}, held {d_held:.3f} | frame free: {fr[0]:.3f} deg, "
        f"{fr[1]:.1e}, {fr[2]:.1e} | held: {fr[3]:.3f} deg, {fr[4]:.1e}, {fr[5]:.1e}",
        flush=True,
    )
