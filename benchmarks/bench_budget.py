"""Error budget of the surface analysis under attacks that keep the connectivity:
the attacked mesh analysed as it is, then with the UNATTACKED mesh's patch frames
(centre, axes, curvature; same faces), then also with its volume frame; and, one
at a time, only the patch centre, only the axes (normal, e1, e2) or only the
curvature taken from the unattacked mesh (the rest of each patch frame placed on
the attacked one). Where D_L recovers says which stage loses the mark.

    python benchmarks/bench_budget.py --meshes fandisk --keys 1

Writes ``benchmarks/results/budget.json`` and ``budget.md``. Meshes: shared ones
(skipped when absent) or zoo names. Connectivity-changing attacks (subdivision,
simplification) are in ``bench_surface.py`` (no oracle: no vertex correspondence).
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

import numpy as np
from bench_surface import load

import jaxmark
from jaxmark.attacks import ATTACKS
from jaxmark.scheme.surface import SurfaceAnalyzer
from jaxmark.scheme.surface.layout import Surface, place_frame
from jaxmark.scheme.watermark import detection_from_coeffs
from jaxmark.spheroidal.legendre import n_coefs

ROOT = Path(__file__).resolve().parents[1]
STEPS = {"noise 0.3%": ("uniform_noise", {"percent": 0.3}), "Taubin 2": ("taubin_smoothing",
                                                                          {"iterations": 2})}  # fmt: skip


def coeffs_with(an, frame, patches, x, p, frames=None):
    y = frame.apply(x)
    c = np.zeros((len(patches), n_coefs(p.n_high)))
    for k, q in enumerate(patches):
        fr = q.frame if frames is None else frames[k]
        c[k, an.rows] = an.patch_coefficients(y, q.faces, fr)
    return c


def mixed_frames(an, a0, xa, part):
    """The unattacked patches' frames placed again on the attacked surface (in the
    unattacked volume frame), with ``part`` ("centre", "axes" or "curvature") taken
    from the unattacked frame."""
    y = a0.frame.apply(xa)
    surface = Surface(y, an.faces)
    out = []
    for q in a0.patches:
        att = place_frame(surface, q.point, q.direction, q.reference, q.frame.radius, 0.0)
        if isinstance(att, str):
            return None
        clean = q.frame
        if part == "centre":
            out.append(att._replace(centre=clean.centre))
        elif part == "axes":
            out.append(att._replace(normal=clean.normal, e1=clean.e1, e2=clean.e2))
        else:
            out.append(att._replace(curvature=clean.curvature))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--meshes", default="fandisk")
    ap.add_argument("--keys", type=int, default=1)
    args = ap.parse_args()
    p = jaxmark.Params(analysis="surface")
    records = []
    for name in args.meshes.split(","):
        mesh = load(name)
        if mesh is None:
            print(f"skip {name}: not available")
            continue
        v, f = mesh
        for k in range(args.keys):
            st = jaxmark.key_streams(f"bench key {k}")
            marked = np.asarray(jaxmark.embed(jaxmark.Mesh(vertices=v, faces=f), st, p).vertices)
            an = SurfaceAnalyzer(len(v), f, p)
            x = marked[an.vertices]
            a0 = an.analyze(x, st, with_maps=False)
            for label, (fn, kw) in STEPS.items():
                xa = ATTACKS[fn](marked, f, **kw, seed=1)[0][an.vertices]
                a1 = an.analyze(xa, st, with_maps=False, require_all=False)
                rec = {
                    "mesh": name,
                    "key": k,
                    "attack": label,
                    "full": float(detection_from_coeffs(a1.coeffs, a1.patch_ids, st, p).d_low),
                }
                same = np.array_equal(a1.patch_ids, a0.patch_ids)
                rec["same_patches"] = bool(same)
                c = coeffs_with(an, a1.frame, a0.patches, xa, p)
                rec["clean_patch_frames"] = float(
                    detection_from_coeffs(c, a0.patch_ids, st, p).d_low
                )
                c = coeffs_with(an, a0.frame, a0.patches, xa, p)
                rec["clean_patch_and_volume_frames"] = float(
                    detection_from_coeffs(c, a0.patch_ids, st, p).d_low
                )
                for part in ("centre", "axes", "curvature"):
                    frames = mixed_frames(an, a0, xa, part)
                    rec[f"clean_{part}_only"] = (
                        None
                        if frames is None
                        else float(
                            detection_from_coeffs(
                                coeffs_with(an, a0.frame, a0.patches, xa, p, frames),
                                a0.patch_ids,
                                st,
                                p,
                            ).d_low
                        )
                    )
                rec["load_average"] = os.getloadavg()[0]
                records.append(rec)
                print(json.dumps(rec), flush=True)
    out = ROOT / "benchmarks" / "results"
    (out / "budget.json").write_text(json.dumps(records, indent=1))
    lines = ["| mesh | key | attack | D_L as analysed | + unattacked patch frames | + unattacked volume frame | unattacked centre only | axes only | curvature only |",
             "|---|---|---|---|---|---|---|---|---|"]  # fmt: skip

    def cell(x):
        return "-" if x is None else f"{x:.3f}"

    for r in records:
        lines.append(
            f"| {r['mesh']} | {r['key']} | {r['attack']} | {r['full']:.3f} | "
            f"{r['clean_patch_frames']:.3f} | {r['clean_patch_and_volume_frames']:.3f} | "
            f"{cell(r['clean_centre_only'])} | {cell(r['clean_axes_only'])} | "
            f"{cell(r['clean_curvature_only'])} |"
        )
    (out / "budget.md").write_text(
        "# Error budget of the surface analysis (same-connectivity attacks)\n\n"
        "`python benchmarks/bench_budget.py --meshes " + args.meshes + f" --keys {args.keys}`\n\n"
        "D_L of the marked mesh under each attack (detection at Pfa 1e-9 needs about "
        "0.75), with stages taken from the UNATTACKED mesh. The last three columns: "
        "the unattacked volume frame, each patch frame placed again on the attacked "
        "surface, and only its centre, only its axes (normal, e1, e2) or only its "
        "curvature from the unattacked frame. Written by `bench_budget.py`.\n\n"
        + "\n".join(lines)
        + "\n"
    )


if __name__ == "__main__":
    main()
