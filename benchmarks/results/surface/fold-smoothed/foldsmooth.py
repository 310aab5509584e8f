"""Probe: the fold test's cell rule with each face's chart orientation taken from the
surface's vector area smoothed over a ball of sigma = L_M / 16 (reach 2 sigma), instead of
the face's own chart orientation. Noise crumples average out of a ball's vector area
(it depends on the rim); overhangs wider than the ball keep their reversed sign."""
import sys, numpy as np, scipy.sparse as sp
import jaxmark
import jaxmark.scheme.surface.charts as SC
import jaxmark.scheme.surface.analysis as SA
from jaxmark.scheme.watermark import analyzer_for, _streams
from jaxmark.attacks import find_attack

SIG = float(__import__("os").environ.get("FOLD_SIGMA", "0.0625"))
orig = SC.patch_faces
log = []


def smoothed_sign(surface, frame, faces):
    c = surface.centroid[faces]
    s = SIG * frame.radius
    pairs = surface.tree.query_ball_point(c, 2.0 * s)
    rows = np.repeat(np.arange(len(faces)), [len(p) for p in pairs])
    cols = np.concatenate([np.asarray(p, dtype=np.int64) for p in pairs])
    d2 = ((surface.centroid[cols] - c[rows]) ** 2).sum(axis=1)
    w = np.exp(-d2 / (2 * s * s)) * surface.area[cols]
    W = sp.csr_matrix((w, (rows, cols)), shape=(len(faces), len(surface.area)))
    vec = W @ surface.normal  # (p, 3) smoothed vector area
    # m = grad X x grad Y of the chart at each centroid (central differences).
    eps = 1e-6 * frame.radius
    g = []
    for ax in range(3):
        e = np.zeros(3); e[ax] = eps
        a = SC.chart_xy(c + e, frame.centre, frame.e1, frame.e2, frame.normal, frame.curvature)
        b = SC.chart_xy(c - e, frame.centre, frame.e1, frame.e2, frame.normal, frame.curvature)
        g.append((a - b) / (2 * eps))
    gx = np.stack([gi[:, 0] for gi in g], axis=1)
    gy = np.stack([gi[:, 1] for gi in g], axis=1)
    m = np.cross(gx, gy)
    return np.sign((vec * m).sum(axis=1))


def fold_share_smoothed(xy, sign, cell):
    a = np.abs(SC.signed_areas(xy))
    ij = np.floor(xy.mean(axis=1) / cell).astype(np.int64)
    ij -= ij.min(axis=0)
    _, inv = np.unique(ij[:, 0] * (int(ij[:, 1].max()) + 1) + ij[:, 1], return_inverse=True)
    fwd = np.bincount(inv, weights=np.where(sign > 0, a, 0.0))
    rev = np.bincount(inv, weights=np.where(sign > 0, 0.0, a))
    total = float((fwd + rev).sum())
    folded = rev > fwd / 3.0
    return float((fwd + rev)[folded].sum() / total) if total > 0 else 1.0


MODE = "old"


def patch_faces(surface, frame, fold_ratio):
    faces, fold = orig(surface, frame, 1e9)  # region, old share
    if faces is None:
        return None, fold
    v, f = surface.vertices, surface.faces
    xy = SC.chart_xy(v, frame.centre, frame.e1, frame.e2, frame.normal, frame.curvature)
    sgn = smoothed_sign(surface, frame, faces)
    new = fold_share_smoothed(xy[f[faces]], sgn, SC.FOLD_CELL * frame.radius)
    log.append((round(frame.radius, 4), round(fold, 4), round(new, 4)))
    use = fold if MODE == "old" else new
    return (faces if use <= fold_ratio else None), use


SA.patch_faces = patch_faces
