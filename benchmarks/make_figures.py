"""Regenerate the README's pictures: a watermarked mesh coloured by the watermark's displacement.

    python benchmarks/make_figures.py                  # docs/img/displacement-blob.png
    python benchmarks/make_figures.py --mesh bunny     # docs/img/displacement-bunny.png
    python benchmarks/make_figures.py --mesh all       # both (bunny only where the file exists)

``blob`` is the demo's procedural mesh (``jaxmark.bumpy_blob(5)``, 10,242 vertices), so it can
be made anywhere; ``bunny`` is ``../shared/meshes/bunny.obj`` (34,834 vertices), skipped with a
message when that folder is absent. Both use the paper's parameters (``jaxmark.Params()``: K = 7,
N_L = 5, N_H = 12, c = 0.01) and a fixed key.

Each picture shows two views of the watermarked mesh, its faces coloured by the component of
the displacement along the vertex normal (relative to the bounding-box diagonal), with the
borders l = L_M of the patches the key placed drawn on the side facing the viewer. Rendering is
matplotlib's Agg backend (``Poly3DCollection`` with Lambert shading), and embedding is
deterministic, so the same package and matplotlib versions give the same file; the PNG is
reduced to a 256-colour palette to stay small.
"""

from __future__ import annotations

import argparse
import io
import sys
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection  # noqa: E402
from PIL import Image  # noqa: E402

import jaxmark  # noqa: E402
from jaxmark.mesh.geometry import vertex_normals  # noqa: E402
from jaxmark.scheme.analysis import Analyzer  # noqa: E402
from jaxmark.scheme.charts import build_chart  # noqa: E402
from jaxmark.scheme.layout import draw_candidates  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SHARED_MESHES = ROOT.parent / "shared" / "meshes"
KEY = "jaxmark README figure"
LIGHT = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
PALETTE = [plt.cm.tab10(k)[:3] for k in range(10)]

# name -> two views (elev, azim), and the map from the file's axes to the drawing's (z up)
VIEWS = {
    "blob": ((30, -60), (-30, 120)),
    "bunny": ((15, -60), (15, 120)),
}
Z_UP = {
    "blob": np.eye(3),
    "bunny": np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]),  # the OBJ is y-up
}


def load(name: str) -> jaxmark.Mesh | None:
    if name == "blob":
        v, f = jaxmark.bumpy_blob(subdivisions=5)
        return jaxmark.Mesh(vertices=v, faces=f)
    path = SHARED_MESHES / f"{name}.obj"
    if not path.exists():
        print(f"make_figures: {path} not found; skipping {name}", file=sys.stderr)
        return None
    return jaxmark.load_mesh(path)


def patch_borders(mesh: jaxmark.Mesh, params: jaxmark.Params):
    """(vertex ids of the analysed component, [(l over those vertices, L_M)]) of the key's
    patches on the unmarked mesh, the ones the embedder fixes its targets on."""
    analyzer = Analyzer(mesh.n_vertices, np.asarray(mesh.faces), params)
    x = np.asarray(mesh.vertices)[analyzer.vertices]
    streams = jaxmark.key_streams(KEY)
    prep = analyzer.prepare(x)
    analysis = analyzer.analyze(x, streams, prepared=prep)
    cand = draw_candidates(streams, params.n_candidates, params.radius_min, params.radius_max)
    n = len(analyzer.vertices)
    out = []
    for j, r in zip(analysis.patch_ids, analysis.radii, strict=True):
        face, bary, _ = prep.rays.first_hit(cand.directions[j])
        chart = build_chart(
            prep.smoothed, analyzer.fill.faces, prep.normals, prep.areas, prep.geodesics,
            face, bary, r, cand.references[j], params.fold_ratio,
        )  # fmt: skip
        out.append((chart.l[:n], chart.radius))
    return analyzer.vertices, out


def draw(ax, v, f, rgb, elev, azim):
    tri = v[f]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    col = rgb * (0.35 + 0.65 * np.abs(n @ LIGHT))[:, None]
    ax.add_collection3d(Poly3DCollection(tri, facecolors=col, edgecolors=col, linewidths=0.1))
    lo, hi = v.min(0), v.max(0)
    ax.set(xlim=(lo[0], hi[0]), ylim=(lo[1], hi[1]), zlim=(lo[2], hi[2]))
    ax.set_box_aspect(hi - lo, zoom=1.2)
    ax.view_init(elev=elev, azim=azim)
    ax.computed_zorder = False
    ax.set_axis_off()
    e, a = np.radians(elev), np.radians(azim)
    return n @ np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)]) > 0


def level_set(v, f, values, level, front):
    """Segments (s, 2, 3) of values = level on the faces marked ``front``."""
    s = values[f[front]] - level
    tri = v[f[front]]
    segs = []
    for t in range(len(s)):
        pts = [
            (s[t, b] * tri[t, a] - s[t, a] * tri[t, b]) / (s[t, b] - s[t, a])
            for a, b in ((0, 1), (1, 2), (2, 0))
            if (s[t, a] < 0) != (s[t, b] < 0)
        ]
        if len(pts) == 2:
            segs.append(pts)
    return segs


def figure(name: str, out_dir: Path) -> Path | None:
    mesh = load(name)
    if mesh is None:
        return None
    params = jaxmark.Params()
    t0 = time.perf_counter()
    marked, trace = jaxmark.embed(mesh, KEY, params, return_trace=True)
    t_embed = time.perf_counter() - t0
    det = jaxmark.detect(marked, KEY, params)
    ids, borders = patch_borders(mesh, params)

    v0 = np.asarray(mesh.vertices)
    v1 = np.asarray(marked.vertices)
    f = np.asarray(mesh.faces)
    used = np.zeros(len(v0), bool)
    used[np.unique(f)] = True
    diag = float(np.linalg.norm(v0[used].max(0) - v0[used].min(0)))
    d_normal = 1e4 * np.einsum("ij,ij->i", v1 - v0, vertex_normals(v1, f)) / diag
    lim = float(np.quantile(np.abs(d_normal[used]), 0.995))  # a few extreme vertices saturate
    norm = plt.Normalize(-lim, lim)
    cmap = plt.get_cmap("RdBu_r")
    rgb = cmap(norm(d_normal[f].mean(axis=1)))[:, :3]
    l_full = np.full(len(v0), np.inf)

    fig = plt.figure(figsize=(10, 4.4), dpi=100)
    gs = fig.add_gridspec(1, 3, width_ratios=[1, 1, 0.035])
    shown = v1 @ Z_UP[name].T
    for i, (elev, azim) in enumerate(VIEWS[name]):
        ax = fig.add_subplot(gs[i], projection="3d")
        front = draw(ax, shown, f, rgb, elev, azim)
        for k, (l, radius) in enumerate(borders):
            l_full[:] = np.inf
            l_full[ids] = l
            segs = level_set(shown, f, l_full, radius, front)
            if segs:
                ax.add_collection3d(
                    Line3DCollection(segs, colors=[PALETTE[k % 10]], linewidths=1.2, zorder=5)
                )
    sm = plt.cm.ScalarMappable(norm=norm, cmap=cmap)
    cb = fig.colorbar(sm, cax=fig.add_subplot(gs[2]))
    cb.set_label("normal displacement, 1e-4 of the bbox diagonal")
    rms = np.sqrt(((v1 - v0) ** 2).sum(1)[used].mean()) / diag
    fig.suptitle(
        f"{name}, {int(used.sum()):,} vertices: the watermark's displacement, K = "
        f"{params.n_patches} patches outlined, c = {params.strength}\nRMS displacement "
        f"{rms:.1e} of the bounding-box diagonal; blind detection D_L = {det.d_low:.4f}",
        fontsize=10,
        x=0.45,
    )
    fig.subplots_adjust(left=0.0, right=0.88, bottom=0.02, top=0.88, wspace=0.0)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", metadata={"Software": None})
    plt.close(fig)
    image = Image.open(buf).convert("RGB").quantize(colors=256, method=Image.Quantize.FASTOCTREE)
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / f"displacement-{name}.png"
    image.save(path, optimize=True)
    print(
        f"{path.relative_to(ROOT) if path.is_relative_to(ROOT) else path}: "
        f"{path.stat().st_size / 1024:.0f} KB; embed {t_embed:.1f} s, "
        f"{len(trace.d_low) - 1} iterations, D_L {det.d_low:.5f}"
    )
    return path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--mesh", choices=["blob", "bunny", "all"], default="blob")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "img")
    args = ap.parse_args(argv)
    names = ["blob", "bunny"] if args.mesh == "all" else [args.mesh]
    for name in names:
        figure(name, args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
