"""Patch layout (Section IV.B) as a function of the surface: key lines, their
crossing with the surface, a local frame from area integrals.

The paper casts a ray from the centre of mass; that misses on open, thin and
non-star-shaped meshes. Here a candidate patch j is placed as follows, in the
normalized frame, every step an integral over the triangles of the ORIGINAL
surface with weights that are smooth functions of position (so that a new
tessellation, noise or a mild smoothing moves the result continuously and
little):

1. the key draws a point q_j uniformly in a ball of radius ``SEED_RADIUS``; its
   line runs through q_j along the normal of the volume's inertia ellipsoid
   there (:func:`line_directions`; on a round body the paper's ray);
2. the line's crossing with the surface nearest q_j (skipped when a second
   crossing lies within ``LINE_MARGIN`` L_M: a decision an attack could flip);
3. window: around that point, the Gaussian-weighted (width s = ``WINDOW`` L_M)
   mean position and mean normal of the surface; the window's coherence
   |int w n dA| / (2 pi s^2), its vector area against that of a plane through
   the window, says whether it sees one sheet (a candidate below
   ``min_coherence`` is skipped: two sheets, a thin part the window wraps, a
   fold). The vector area of a piece of surface depends on its rim only, so
   roughness inside the window leaves it: under 0.7% noise the median coherence
   of the horse's windows stays 0.63-0.67 (clean) -> 0.66-0.67. The earlier
   ratio |int w n dA| / int w dA divided by the area, which noise inflates
   (0.50-0.53 -> 0.34-0.35: no patch could be placed);
4. the centre c: where the line meets the plane through the window's mean along
   its normal, ``CENTRE_STEPS`` times with the window moved there. The centre
   therefore moves only with the surface's offset along the line: the earlier
   rule (the window around the key point's soft nearest point) turned a tilt of
   the surface into a tangential shift of the key point's distance, up to 2 L_M,
   times the tilt (20-40x the drift under Taubin smoothing and noise,
   ``benchmarks/results/surface/line-centre/``). A candidate is skipped where the
   line meets the window's plane at less than ``MIN_INCIDENCE`` (cosine); the
   face where the line through c along the normal meets the surface seeds the
   patch's connected region;
5. the zero-angle direction e1: the key's reference direction made perpendicular
   to the line, then projected on the tangent plane (at least MIN_INCIDENCE
   long, so never ill-defined);
6. the patch curvature k: the least-squares paraboloid h = a - k |t|^2 / 2 of the
   surface within distance ``CURVATURE_REACH`` L_M of c (weights
   (1 - d^2/L^2)^2), which the chart (:mod:`jaxmark.scheme.surface.charts`) uses
   to follow the surface.

The normal is the patch window's own, so it follows a tilt of the patch: the
analysis leaves the tilt pair (n = 1, m = +-1) out (see
:class:`~jaxmark.scheme.surface.SurfaceAnalyzer`).
"""

from __future__ import annotations

from functools import partial
from typing import NamedTuple

import jax
import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

from jaxmark.kernel_cache import kernel
from jaxmark.scheme.sampling import RULE_POINTS, RULE_WEIGHTS, composite_rule
from jaxmark.scheme.surface.window import WindowTable

SEED_RADIUS = 1.2
WINDOW = 0.7
CURVATURE_REACH = 1.5
FIT_LEVEL = 2
"""The curvature fit's weight (1 - d^2/R^2)^2 ends at d = R with a jump in its second
derivative: the 7-point rule on a face that the sphere d = R cuts errs by O(h^3), and
a new tessellation (even a midpoint subdivision of the identical surface) moved k by up
to 5.6% (fandisk, Table I's five keys) and the subdivided mesh's D_L to 0.9885. Those faces are
integrated over their FIT_LEVEL-fold midpoint subdivision (``FIT_POINTS``); with it the
same keys keep k to 4e-5 and D_L at 0.999-0.9999 (``results/surface/midpoint/``)."""
FIT_POINTS, FIT_WEIGHTS = composite_rule(FIT_LEVEL)
MIN_REFERENCE = 0.5
LINE_MARGIN = 0.5
MIN_INCIDENCE = 0.5
CENTRE_STEPS = 2
"""Fixed-point steps of the centre (step 4). The first centre lies on the plane of
the one face the key line meets, and each step shrinks that face's weight. In the
embedder's derivative map that face's corners were a lever far cheaper than the
window's integral (a vertex's area against the window's): on one bunny key (Table
I trial 1) the minimum-norm step moved one vertex 0.6 edge lengths and the loop
stalled at D_L 0.80-0.85 for 12 iterations.
:func:`~jaxmark.scheme.surface.frame_derivative.frame_of_surface` now holds the first
centre fixed in the derivative (the analysis is unchanged): that key
converges in 4 iterations, the fandisk keys 0-1 in 3 (were 2), the bunny key 0 in
2. 4 steps had fixed that key too, but left the fandisk and the bunny key 0 at 12
iterations (D_L 0.93, 0.97)."""


class Candidates(NamedTuple):
    """Key-seeded candidate patches, in the order they are tried: points (N, 3) in
    the normalized frame, radii (N,) as fractions of the radius unit, references
    (N, 3) unit vectors fixing each patch's zero angle."""

    points: np.ndarray
    radii: np.ndarray
    references: np.ndarray


def draw_candidates(streams, n: int, radius_min: float, radius_max: float) -> Candidates:
    """Draw ``n`` candidates from the key's centre, radius and reference streams."""
    d, u, r, ref = (
        np.array(t)
        for t in _draws(streams.centres, streams.radii, streams.reference, n,
                        float(radius_min), float(radius_max))
    )  # fmt: skip
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    rad = u ** (1.0 / 3.0) * SEED_RADIUS
    ref /= np.linalg.norm(ref, axis=1, keepdims=True)
    return Candidates(points=d * rad[:, None], radii=r, references=ref)


@partial(kernel, static_argnums=3)
def _draws(centres, radii, reference, n, radius_min, radius_max):
    """The random draws of :func:`draw_candidates`, in one compiled kernel (each eager
    draw was a kernel of its own to trace and load in every new process)."""
    kd, kr = jax.random.split(centres)
    return (
        jax.random.normal(kd, (n, 3)),
        jax.random.uniform(kr, (n,)),
        jax.random.uniform(radii, (n,), minval=radius_min, maxval=radius_max),
        jax.random.normal(reference, (n, 3)),
    )


def line_directions(points: np.ndarray, covariance: np.ndarray) -> np.ndarray:
    """(N, 3) unit directions of the candidates' lines: the normal, at each key
    point q, of the ellipsoid q^T C^-1 q = const of the enclosed volume's
    covariance C (normalized frame), i.e. C^-1 q. On a round body these are the
    paper's rays from the centre of mass; on an elongated one (a tube) they run
    across the long axis and on a flat one (a plate) through it, so that they meet
    the surface near its normal wherever the body is roughly its ellipsoid. C^-1
    is a smooth function of the frame's moments, also where eigenvalues coincide."""
    d = np.linalg.solve(covariance, np.asarray(points, dtype=np.float64).T).T
    n = np.linalg.norm(d, axis=1, keepdims=True)
    return np.divide(d, n, out=np.zeros_like(d), where=n > 0)


class PatchFrame(NamedTuple):
    """A placed patch's local frame: centre c (3,) on the surface, tangent axes
    e1, e2 and normal nu (3,), curvature k, radius L_M, the face the centre lies
    in, the window normal's coherence, and the faces each step used (``support``: the
    face the key line meets, the window's, the curvature fit's on the 7-point rule
    and on the composite rule)."""

    centre: np.ndarray
    e1: np.ndarray
    e2: np.ndarray
    normal: np.ndarray
    curvature: float
    radius: float
    face: int
    coherence: float
    support: tuple = ()


class Surface:
    """Per-face data of one mesh (V (n, 3), F (m, 3)) for the layout: centroids and
    areas, a k-d tree of the centroids, the face adjacency across edges (for the
    patch's connected region), and the window table (:class:`WindowTable`, built on
    the device from V and F when the first window is asked for). The window's and
    the curvature fit's integrals take the 7-point rule on every face (once one point
    per face, the centroid: an error of order (face / window)^2 that a new
    tessellation changes). ``adjacency``: the
    face adjacency (:func:`face_adjacency`), when the caller has it (it depends on
    the connectivity only)."""

    def __init__(self, vertices: np.ndarray, faces: np.ndarray, adjacency=None):
        self.vertices = vertices
        self.faces = faces
        tri = vertices[faces]
        cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        dbl = np.linalg.norm(cross, axis=1)
        self.area = 0.5 * dbl
        self.centroid = (tri[:, 0] + tri[:, 1] + tri[:, 2]) / 3.0
        self.tree = cKDTree(self.centroid)
        self.total_area = float(self.area.sum())
        self.adjacency = face_adjacency(faces, len(vertices)) if adjacency is None else adjacency
        # A face can meet a line only if its centroid lies within its farthest
        # corner's distance of it.
        d = tri - self.centroid[:, None]
        self.reach2 = float(np.einsum("fcd,fcd->fc", d, d).max()) if len(faces) else 0.0
        self._windows = None

    def ball(self, c: np.ndarray, reach: float) -> np.ndarray:
        """Indices of the faces whose centroid lies within ``reach`` of c."""
        return np.asarray(self.tree.query_ball_point(c, reach), dtype=np.int64)

    def window_steps(self, c0, point, direction, radius):
        """Step 4's ``CENTRE_STEPS`` fixed-point steps for B windows at once (rows:
        first centre c0, key point, unit line direction (each (B, 3)), radius (B,)):
        per window and step, (coherence |int w n dA| / (2 pi s^2), cosine of the
        line r with the unit mean normal nu, nu, the next centre) as arrays (B, S),
        (B, S), (B, S, 3), (B, S, 3), each step's window exp(-|p - c|^2 / 2 s^2)
        (s = ``WINDOW`` radius) at the centre the step before gave, over the faces
        within :func:`window_reach` of c0 (:class:`WindowTable`). The caller tests
        each step in order; the steps after one that fails (an empty or cancelling
        window: coherence 0 or NaN) are not used."""
        if self._windows is None:
            self._windows = WindowTable(self.vertices, self.faces, self.centroid)
        radius = np.asarray(radius, dtype=np.float64)
        return self._windows.steps(
            c0, point, direction, WINDOW * radius, window_reach(radius), CENTRE_STEPS
        )

    def line_hits(self, q: np.ndarray, r: np.ndarray) -> list:
        """Every crossing of the line q + t r (r a unit vector) with the surface, as
        (face, t) pairs ordered by |t|."""
        d = self.centroid - q
        along = d @ r
        near = np.flatnonzero(np.einsum("ij,ij->i", d, d) - along * along <= self.reach2)
        if len(near) == 0:
            return []
        t, hit = _crossings(self.vertices[self.faces[near]], q, r)
        h = np.flatnonzero(hit)
        h = h[np.argsort(np.abs(t[h]), kind="stable")]
        return [(int(near[i]), float(t[i])) for i in h]

    def line_hit(self, c: np.ndarray, nu: np.ndarray, reach: float):
        """(face, point) where the line c + t nu (nu a unit vector) meets the faces
        whose centroid lies within ``reach`` of c, smallest |t|, or None. Only the
        faces near the line (their centroid within their farthest corner's distance
        of it) are tested: no other face can meet it."""
        d = self.centroid - c
        along = d @ nu
        d2 = np.einsum("ij,ij->i", d, d)
        idx = np.flatnonzero((d2 <= reach * reach) & (d2 - along * along <= self.reach2))
        if len(idx) == 0:
            return None
        t, hit = _crossings(self.vertices[self.faces[idx]], c, nu)
        if not hit.any():
            return None
        h = np.flatnonzero(hit)
        k = h[np.argmin(np.abs(t[h]))]
        return int(idx[k]), c + t[k] * nu

    def curvature(self, c, e1, e2, nu, radius):
        """(k of the paraboloid h = -k |t|^2 / 2 fitted within distance ``radius`` of
        c, (the faces on the 7-point rule, the faces on the composite rule)): every
        face that can hold a point within ``radius`` (its centroid within radius plus
        the largest centroid-corner distance, not the centroid alone: the faces the
        sphere cuts are what a new tessellation changes), those with a corner beyond
        ``radius`` integrated by the composite rule ``FIT_POINTS`` (:func:`fit_sums`;
        the JAX twin that the embedder differentiates takes the two sets apart).
        The corners are taken into the patch frame first and the rule points formed
        there (the rule is barycentric, so this is the same sum; 3x faster than
        gathering the stored rule points)."""
        idx = np.asarray(
            self.tree.query_ball_point(c, radius + np.sqrt(self.reach2)), dtype=np.int64
        )
        rel = self.vertices[self.faces[idx]] - c
        inner = np.einsum("fcd,fcd->fc", rel, rel).max(axis=1) <= radius * radius
        q = rel @ np.stack([e1, e2, nu], axis=1)  # (F, corner, e1 / e2 / nu)
        sums = np.zeros(5)
        for sel, rule, weights in (
            (inner, RULE_POINTS, RULE_WEIGHTS),
            (~inner, FIT_POINTS, FIT_WEIGHTS),
        ):
            if sel.any():
                qs = q[sel]
                pts = (qs.transpose(0, 2, 1).reshape(-1, 3) @ rule.T).reshape(len(qs), 3, -1)
                area = self.area[idx[sel]][:, None] * weights[None, :]
                sums += fit_sums(pts[:, 0], pts[:, 1], pts[:, 2], area, radius)
        return float(paraboloid_curvature(sums)), (idx[inner], idx[~inner])


def window_reach(radius):
    """How far from the first centre a window's faces reach: 4 s + L_M (s = ``WINDOW``
    L_M; the L_M leaves room for the centre steps' moves along the line)."""
    return 4.0 * WINDOW * radius + radius


def segment_distance(c: np.ndarray, edges: np.ndarray) -> float:
    """The distance from point c (3,) to the nearest of the segments ``edges``
    (E, 2, 3)."""
    a, ab = edges[:, 0], edges[:, 1] - edges[:, 0]
    t = np.clip(np.einsum("ij,ij->i", c - a, ab) / np.maximum((ab * ab).sum(axis=1), 1e-300), 0, 1)
    return float(np.sqrt(((a + t[:, None] * ab - c) ** 2).sum(axis=1).min()))


def _crossings(tri, q, r):
    """(t (F,), hit (F,)) of the line q + t r against triangles tri (F, 3, 3)
    (Moller-Trumbore): the line parameter of each face's plane and whether the line
    passes through the face."""
    v0, e1, e2 = tri[:, 0], tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    p = np.cross(r, e2)
    det = np.einsum("ij,ij->i", e1, p)
    ok = np.abs(det) > 1e-300
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    s = q - v0
    bu = np.einsum("ij,ij->i", s, p) * inv
    qq = np.cross(s, e1)
    bv = (qq @ r) * inv
    t = np.einsum("ij,ij->i", e2, qq) * inv
    return t, ok & (bu >= 0) & (bv >= 0) & (bu + bv <= 1)


def fit_sums(u, v, h, area, radius, xp=np):
    """(5,) = the sums of w, w t2, w t2^2, w h and w t2 h of the curvature fit at points
    whose patch-frame coordinates (along e1, e2, nu from the centre) are u, v, h (any
    shape, with area weights ``area``): t2 = u^2 + v^2, and w the weight
    (1 - (t2 + h^2) / radius^2)^2 (zero beyond radius) times the area (numpy, or JAX
    with ``xp=jax.numpy``)."""
    t2 = u * u + v * v
    w = xp.maximum(1.0 - (t2 + h * h) / radius**2, 0.0) ** 2 * area
    wt = w * t2
    return xp.stack([w.sum(), wt.sum(), (wt * t2).sum(), (w * h).sum(), (wt * h).sum()])


def paraboloid_curvature(sums):
    """k of the weighted least-squares fit h = a - k t2 / 2 (a constant: the centre
    lies off the surface) from its sums (:func:`fit_sums`); numpy or JAX."""
    sw, st, stt, sh, sth = sums[0], sums[1], sums[2], sums[3], sums[4]
    return -2.0 * (sw * sth - st * sh) / (sw * stt - st * st)


def face_adjacency(faces: np.ndarray, n_vertices: int) -> sp.csr_matrix:
    """Symmetric (m, m) adjacency of faces sharing an edge."""
    m = len(faces)
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    fid = np.tile(np.arange(m), 3)
    key = np.sort(e, axis=1)
    kk = key[:, 0] * (n_vertices + 1) + key[:, 1]
    order = np.argsort(kk, kind="stable")
    ks = kk[order]
    same = ks[1:] == ks[:-1]
    i1, i2 = fid[order[:-1][same]], fid[order[1:][same]]
    a = sp.coo_matrix((np.ones(len(i1)), (i1, i2)), shape=(m, m)).tocsr()
    return (a + a.T).tocsr()


def line_start(point, direction, reference, radius: float, hits):
    """Steps 1-2 of the module docstring for one candidate at one radius: the first
    centre (3,), where the candidate's line first crosses the surface, or the reason
    (a short string) it is skipped. ``hits``: the line's crossings
    (:meth:`Surface.line_hits`)."""
    if not np.linalg.norm(direction) > 0.5:
        return "key point at the centre"
    if np.linalg.norm(across_line(reference, direction, normalize=False)) < MIN_REFERENCE:
        return "reference"
    if len(hits) == 0:
        return "no surface along the line"
    if len(hits) > 1 and abs(hits[1][1]) - abs(hits[0][1]) < LINE_MARGIN * radius:
        return "ambiguous"
    return point + hits[0][1] * direction


def place_frame(
    surface: Surface,
    point,
    direction,
    reference,
    radius: float,
    min_coherence: float,
    hits=None,
    centre_test=None,
    steps=None,
    report=None,
    lenient: bool = False,
):
    """Steps 2-6 of the module docstring for one candidate (its key point, the unit
    direction of its line, see :func:`line_directions`, and its reference): a
    PatchFrame, or the reason (a short string) it was skipped. ``hits``: the line's
    crossings (:meth:`Surface.line_hits`), which do not depend on the radius, when
    the caller tries several. ``centre_test(c, radius)``: the caller's own tests of
    the centre (None, or its reason to skip), run as soon as the centre is known, so
    that a candidate the caller would reject costs no normal and no curvature fit.
    ``steps()``: the window's centre steps for this candidate and radius (one row
    of :meth:`Surface.window_steps`), asked for once the line has given a first
    centre, when the caller evaluates windows in batches. ``report`` (a dict, or
    None) receives the smallest window coherence and incidence of the centre steps
    (``"coherence"``, ``"incidence"``) once they are known; ``lenient`` skips the
    coherence, incidence and centre tests (a layout fork that accepts a candidate
    those rejected: :mod:`jaxmark.scheme.surface.forks`), still refusing a window that
    is empty or cancels."""
    r = direction
    hits = surface.line_hits(point, r) if hits is None else hits
    c = line_start(point, r, reference, radius, hits)
    if isinstance(c, str):
        return c
    near = np.array([hits[0][0]], dtype=np.int64)
    if steps is None:
        row = tuple(a[0] for a in surface.window_steps(c[None], point[None], r[None], [radius]))
    else:
        row = steps()
    coh, cos_a, nus, centres = row
    if report is not None:
        report["coherence"] = float(np.min(coh[:CENTRE_STEPS]))
        report["incidence"] = float(np.min(np.abs(cos_a[:CENTRE_STEPS])))
    for k in range(CENTRE_STEPS):
        if lenient and coh[k] > 0 and np.isfinite(cos_a[k]):
            continue
        if not (coh[k] >= min_coherence and np.isfinite(cos_a[k])):  # also empty or cancelling
            return "coherence"
        if abs(cos_a[k]) < MIN_INCIDENCE:
            return "grazing"
    coh, nu, c_next = float(coh[-1]), nus[-1], centres[-1]
    if centre_test is not None and not lenient:
        reason = centre_test(c_next, radius)
        if reason is not None:
            return reason
    hit = surface.line_hit(c_next, nu, 2.0 * radius)
    if hit is None:
        return "no surface along the normal"
    face, _ = hit
    t = across_line(reference, r)
    t = t - (t @ nu) * nu
    e1 = t / np.linalg.norm(t)
    e2 = np.cross(nu, e1)
    k, (fit_inner, fit_cut) = surface.curvature(c_next, e1, e2, nu, CURVATURE_REACH * radius)
    if not np.isfinite(k):  # a degenerate fit (a window the tests above would reject)
        return "curvature"
    win = surface.ball(c, window_reach(radius))
    support = (near, win, fit_inner, fit_cut)
    return PatchFrame(c_next, e1, e2, nu, k, float(radius), face, coh, support)


def across_line(reference, r, normalize=True):
    """The key's reference direction made perpendicular to the line direction r
    (unit, when ``normalize``): the patch normal lies within acos(MIN_INCIDENCE) of
    +-r, so the reference's projection on the tangent plane is at least
    MIN_INCIDENCE long and the zero angle is never ill-defined (numpy or JAX)."""
    t = reference - (reference @ r) * r
    return t / (t @ t) ** 0.5 if normalize else t
