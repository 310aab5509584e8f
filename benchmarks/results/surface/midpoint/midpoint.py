"""Where midpoint subdivision (the identical surface) costs the surface analysis D_L:
each marked mesh W and its midpoint subdivision W' (igl.upsample keeps W's vertices
first), analysed blind, then with W's stages held one at a time on W' (cumulatively):
its volume frame, its layout's candidates and radii (each frame placed again on W'),
and its patch frames themselves (only the quadrature over W's finer triangles left).
Usage: midpoint.py MESH KEYS [C] (default surface Params; MESH a shared file, Table I's
trial streams, or a zoo shape, bench_surface.py's keys)."""
import json
import sys

import numpy as np

import jaxmark
from jaxmark.attacks.subdivision import midpoint_subdivision
from jaxmark.scheme.surface.charts import patch_faces
from jaxmark.scheme.surface.layout import Surface, place_frame
from jaxmark.scheme.watermark import _streams, analyzer_for, detection_from_coeffs
from jaxmark.spheroidal.legendre import n_coefs

import os
if os.environ.get("FIT_LEVEL"):
    import curvature_fit
    curvature_fit.install(int(os.environ["FIT_LEVEL"]))
if os.environ.get("TAPER_LEVEL"):  # the taper band's refinement (0: the MAX_EDGE levels alone)
    import jaxmark.scheme.surface.quadrature as Q

    Q.TAPER_LEVEL = int(os.environ["TAPER_LEVEL"])
mesh, keys = sys.argv[1], [int(k) for k in sys.argv[2].split(",")]
# MESH: a file of ../shared/meshes (Table I's trial streams) or a zoo shape ("bench key K")
c = float(sys.argv[3]) if len(sys.argv) > 3 else 0.01
tag = mesh.split(".")[0]
if "." in mesh:
    m = jaxmark.load_mesh(f"/work/shared/meshes/{mesh}")
else:  # a zoo shape, with bench_surface.py's keys ("bench key K")
    from jaxmark.mesh.zoo import zoo_mesh

    m = jaxmark.Mesh(*zoo_mesh(mesh))
p = jaxmark.Params(analysis="surface", strength=c)


def dl(coeffs, ids, st):
    return round(float(detection_from_coeffs(coeffs, ids, st, p).d_low), 4)


def held(an, y, patches, frames=None):
    """Coefficients on normalized positions y of W' with W's patches: each frame placed
    again (frames None) or W's frames themselves."""
    surf = Surface(y, an.faces)
    out = np.zeros((len(patches), n_coefs(p.n_high)))
    for i, q in enumerate(patches):
        fr = q.frame if frames else place_frame(surf, q.point, q.direction, q.reference, q.frame.radius, 0.0)
        if isinstance(fr, str):
            return None, None
        if frames:  # W's face index means nothing on W': find the face under W's centre
            hit = surf.line_hit(fr.centre, fr.normal, 2.0 * fr.radius)
            fr = fr._replace(face=hit[0])
        faces, _ = patch_faces(surf, fr, 1e9)
        if faces is None:
            return None, None
        out[i, an.rows] = an.patch_coefficients(y, faces, fr)
    return out, surf


for k in keys:
    st = _streams(f"jaxmark-evaluate/0/{tag}/{k}/0") if "." in mesh else jaxmark.key_streams(f"bench key {k}")
    w = jaxmark.embed(m, st, p)
    an = analyzer_for(w.n_vertices, w.faces, p)
    a0 = an.analyze(np.array(w.vertices[an.vertices]), st, with_maps=False)
    xv, fv = midpoint_subdivision(np.array(w.vertices), w.faces)
    an1 = analyzer_for(len(xv), fv, p)
    x1 = xv[an1.vertices]
    a1 = an1.analyze(x1, st, with_maps=False, require_all=False)
    rec = {"mesh": tag, "key": k, "marked": dl(a0.coeffs, a0.patch_ids, st), "subdivided": dl(a1.coeffs, a1.patch_ids, st)}
    rec["same_layout"] = bool(np.array_equal(a1.patch_ids, a0.patch_ids) and np.allclose(a1.radii, a0.radii))
    # the volume frame: W's original vertices are W''s first ones
    y0 = a0.normalized
    n0 = len(y0)
    same_first = bool(np.array_equal(an1.vertices[:n0], an.vertices)) if len(an1.vertices) >= n0 else False
    rec["frame_rms_move"] = float(np.sqrt(np.mean(np.sum((a1.frame.apply(np.array(w.vertices[an.vertices])) - y0) ** 2, 1))))
    if rec["same_layout"]:
        rec["centre_move_LM"] = [round(float(np.linalg.norm(q1.frame.centre - q0.frame.centre) / q0.frame.radius), 6) for q0, q1 in zip(a0.patches, a1.patches)]
        rec["normal_move_deg"] = [round(float(np.degrees(np.arccos(np.clip(q0.frame.normal @ q1.frame.normal, -1, 1)))), 5) for q0, q1 in zip(a0.patches, a1.patches)]
        rec["curvature_rel"] = [round(float(q1.frame.curvature / q0.frame.curvature - 1), 5) for q0, q1 in zip(a0.patches, a1.patches)]
    y1w = a0.frame.apply(x1)  # W''s positions in W's volume frame
    cf, _ = held(an1, y1w, a0.patches)
    rec["held_volume_frame_and_layout"] = dl(cf, a0.patch_ids, st) if cf is not None else None
    cf, _ = held(an1, y1w, a0.patches, frames=True)
    rec["held_all_frames"] = dl(cf, a0.patch_ids, st) if cf is not None else None
    if cf is not None:
        rel = np.abs(cf[:, an.rows] - a0.coeffs[:, an.rows]) / np.maximum(np.abs(a0.coeffs[:, an.rows]), 1e-300)
        rec["held_all_rel_err_median_p90"] = [float(np.median(rel)), float(np.quantile(rel, 0.9))]
        rel = np.abs(a1.coeffs[:, an.rows] - a0.coeffs[:, an.rows]) / np.maximum(np.abs(a0.coeffs[:, an.rows]), 1e-300) if rec["same_layout"] else None
        if rel is not None:
            rec["blind_rel_err_median_p90"] = [float(np.median(rel)), float(np.quantile(rel, 0.9))]
    print(json.dumps(rec), flush=True)
