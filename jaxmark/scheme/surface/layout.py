"""Patch layout (Section IV.B) as a function of the surface: key-seeded points,
soft projection onto the surface, a local frame from area integrals.

The paper casts a ray from the centre of mass; that misses on open, thin and
non-star-shaped meshes. Here a candidate patch j is placed as follows, in the
normalized frame, every step an integral over the triangles of the ORIGINAL
surface with weights that are smooth functions of position (so that a new
tessellation, noise or a mild smoothing moves the result continuously and
little):

1. the key draws a point q_j uniformly in a ball of radius ``SEED_RADIUS``;
2. soft nearest point: the mean of the surface weighted by
   exp(-|p - q|^2 / 2 s^2) (s = ``WINDOW`` L_M): on a plane it is the foot of q,
   it averages noise, and it is defined for any shape;
3. window: around that point, the Gaussian-weighted mean position of the surface
   (width s) and its mean normal over a broader window (width ``NORMAL_WINDOW``
   s); the normal's coherence |int w n dA| / int w dA in the narrow window says
   whether it sees one sheet (a candidate below ``min_coherence`` is skipped: two
   sheets or a sharp fold). The normal's window is broad so that the patch frame
   does not follow the patch: with a window of the patch's own size, tilting the
   patch tilts its frame with it, the tilt-like coefficients (|m| = 1, above all
   n = 1) hardly change, and the closed loop needed up to 10x the distortion
   budget to move them (torus: the minimum-norm step 3.0x the cap with width s,
   2.4x with 2 s, 0.75x with 3 s; the embedding then converges in 8
   iterations, D_L 1.000, where it stalled at 0.86). Area vectors telescope, so
   the broad window also averages out what noise and Taubin smoothing do. A
   candidate is skipped where the two windows' normals differ by more than
   ``MIN_AGREEMENT`` (cosine): there the broad window sees the surface turn away
   (a hemisphere's rim), the chart along it is crushed, and one such patch
   needed 35x the budget;
4. the centre c: the window mean itself (inside a convex surface by about
   k s^2 / 2, which the chart's central projection absorbs: a point of the
   surface right below c has l = 0); the face where the line through c along
   the normal meets the surface seeds the patch's connected region. (Taking
   the centre ON the surface, at that hit, put a single face's noise into every
   chart coordinate: D_L under 0.3% noise 0.59 against 0.78 with clean frames.)
5. the zero-angle direction e1: the key's reference direction projected on the
   tangent plane (skipped when the projection is shorter than 0.5);
6. the patch curvature k: the least-squares paraboloid h = a - k |t|^2 / 2 of the
   surface within distance L_M of c (weights (1 - d^2/L^2)^2), which the chart
   (:mod:`jaxmark.scheme.surface.charts`) uses to follow the surface.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

SEED_RADIUS = 1.2
WINDOW = 0.7
NORMAL_WINDOW = 3.0
MIN_AGREEMENT = 0.9
CURVATURE_REACH = 1.5
MIN_REFERENCE = 0.5


class Candidates(NamedTuple):
    """Key-seeded candidate patches, in the order they are tried: points (N, 3) in
    the normalized frame, radii (N,) as fractions of the radius unit, references
    (N, 3) unit vectors fixing each patch's zero angle."""

    points: np.ndarray
    radii: np.ndarray
    references: np.ndarray


def draw_candidates(streams, n: int, radius_min: float, radius_max: float) -> Candidates:
    """Draw ``n`` candidates from the key's centre, radius and reference streams."""
    kd, kr = jax.random.split(streams.centres)
    d = np.array(jax.random.normal(kd, (n, 3)))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    rad = np.asarray(jax.random.uniform(kr, (n,))) ** (1.0 / 3.0) * SEED_RADIUS
    r = np.asarray(jax.random.uniform(streams.radii, (n,), minval=radius_min, maxval=radius_max))
    ref = np.array(jax.random.normal(streams.reference, (n, 3)))
    ref /= np.linalg.norm(ref, axis=1, keepdims=True)
    return Candidates(points=d * rad[:, None], radii=r, references=ref)


class PatchFrame(NamedTuple):
    """A placed patch's local frame: centre c (3,) on the surface, tangent axes
    e1, e2 and normal nu (3,), curvature k, radius L_M, the face the centre lies
    in, and the window normal's coherence."""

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
    """Per-face quadrature data of one mesh (V (n, 3), F (m, 3)) for the layout:
    centroids, areas, unit normals, a k-d tree of the centroids, and the face
    adjacency across edges (for the patch's connected region)."""

    def __init__(self, vertices: np.ndarray, faces: np.ndarray):
        self.vertices = vertices
        self.faces = faces
        tri = vertices[faces]
        cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        dbl = np.linalg.norm(cross, axis=1)
        self.area = 0.5 * dbl
        self.normal = np.divide(
            cross, dbl[:, None], out=np.zeros_like(cross), where=dbl[:, None] > 0
        )
        self.centroid = tri.mean(axis=1)
        self.tree = cKDTree(self.centroid)
        self.total_area = float(self.area.sum())
        self.adjacency = face_adjacency(faces, len(vertices))

    def soft_nearest(self, q: np.ndarray, s: float):
        """(the exp(-|p - q|^2 / 2 s^2)-weighted mean of the surface, the faces used)."""
        d0, _ = self.tree.query(q)
        idx = np.asarray(self.tree.query_ball_point(q, d0 + 4.0 * s), dtype=np.int64)
        d2 = ((self.centroid[idx] - q) ** 2).sum(axis=1)
        w = np.exp(-(d2 - d2.min()) / (2 * s * s)) * self.area[idx]
        return (w @ self.centroid[idx]) / w.sum(), idx

    def window(self, c: np.ndarray, s: float):
        """(weighted mean position and coherence of a Gaussian window of width s
        around c, unit mean normal of one of width ``NORMAL_WINDOW`` s, faces, and
        the cosine between the two windows' mean normals)."""
        idx = np.asarray(self.tree.query_ball_point(c, 4.0 * NORMAL_WINDOW * s), dtype=np.int64)
        if len(idx) == 0:
            return c, None, 0.0, idx, 0.0
        d2 = ((self.centroid[idx] - c) ** 2).sum(axis=1)
        w = np.exp(-d2 / (2 * s * s)) * self.area[idx]
        narrow = w @ self.normal[idx]
        coherence = float(np.linalg.norm(narrow) / w.sum())
        wn = np.exp(-d2 / (2 * (NORMAL_WINDOW * s) ** 2)) * self.area[idx]
        nvec = wn @ self.normal[idx]
        norm, nn = np.linalg.norm(nvec), np.linalg.norm(narrow)
        if not (norm > 0 and nn > 0):
            return c, None, 0.0, idx, 0.0
        agreement = float(nvec @ narrow / (norm * nn))
        return (w @ self.centroid[idx]) / w.sum(), nvec / norm, coherence, idx, agreement

    def line_hit(self, c: np.ndarray, nu: np.ndarray, reach: float):
        """(face, point) where the line c + t nu meets the surface, smallest |t|, or None."""
        idx = np.asarray(self.tree.query_ball_point(c, reach), dtype=np.int64)
        if len(idx) == 0:
            return None
        tri = self.vertices[self.faces[idx]]
        v0, e1, e2 = tri[:, 0], tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
        p = np.cross(nu, e2)
        det = np.einsum("ij,ij->i", e1, p)
        ok = np.abs(det) > 1e-300
        inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
        s = c - v0
        bu = np.einsum("ij,ij->i", s, p) * inv
        q = np.cross(s, e1)
        bv = (q @ nu) * inv
        t = np.einsum("ij,ij->i", e2, q) * inv
        hit = ok & (bu >= 0) & (bv >= 0) & (bu + bv <= 1)
        if not hit.any():
            return None
        h = np.flatnonzero(hit)
        k = h[np.argmin(np.abs(t[h]))]
        return int(idx[k]), c + t[k] * nu

    def curvature(self, c, e1, e2, nu, radius):
        """(k of the paraboloid h = -k |t|^2 / 2 fitted within distance ``radius`` of
        c, the faces used)."""
        idx = np.asarray(self.tree.query_ball_point(c, radius), dtype=np.int64)
        d = self.centroid[idx] - c
        w = (1.0 - (d * d).sum(axis=1) / radius**2) ** 2 * self.area[idx]
        t2 = (d @ e1) ** 2 + (d @ e2) ** 2
        return float(_paraboloid(w, t2, d @ nu)), idx


def _paraboloid(w, t2, h):
    """k of the weighted least-squares fit h = a - k t2 / 2 (a constant: the centre
    lies off the surface); works on numpy and JAX arrays."""
    sw, st, stt = w.sum(), w @ t2, w @ (t2 * t2)
    sh, sth = w @ h, w @ (t2 * h)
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


def place_frame(surface: Surface, point, reference, radius: float, min_coherence: float):
    """Steps 2-6 of the module docstring for one candidate: a PatchFrame, or the
    reason (a short string) it was skipped."""
    s = WINDOW * radius
    c0, near = surface.soft_nearest(point, s)
    cw, nu, coh, win, agreement = surface.window(c0, s)
    if nu is None or coh < min_coherence:
        return "coherence"
    if agreement < MIN_AGREEMENT:
        return "normal"
    hit = surface.line_hit(cw, nu, 2.0 * radius)
    if hit is None:
        return "no surface along the normal"
    face, _ = hit
    c = cw
    t = reference - (reference @ nu) * nu
    nt = np.linalg.norm(t)
    if nt < MIN_REFERENCE:
        return "reference"
    e1 = t / nt
    e2 = np.cross(nu, e1)
    k, fit = surface.curvature(c, e1, e2, nu, CURVATURE_REACH * radius)
    return PatchFrame(c, e1, e2, nu, k, float(radius), face, coh, (near, win, fit))


def frame_of_surface(near, win, fit, point, reference, radius):
    """The patch frame (13,) = c, e1, e2, nu, k as a JAX function of the corner
    positions of the faces each step of :func:`place_frame` used: ``near``, ``win``
    and ``fit`` are (corners (P, 3, 3), mask (P,)) pairs (padding rows masked out).
    The same arithmetic as :func:`place_frame`, for the embedder's derivatives of
    the frame with respect to the vertices."""
    s = WINDOW * radius

    def faces_data(tri):
        cross = jnp.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        return (
            tri.mean(axis=1),
            0.5 * jnp.sqrt(jnp.sum(cross * cross, axis=1) + 1e-300),
            0.5 * cross,
        )

    (tri, mask) = near
    cen, area, _ = faces_data(tri)
    d2 = jnp.sum((cen - point) ** 2, axis=1)
    d2min = jax.lax.stop_gradient(jnp.min(jnp.where(mask > 0, d2, jnp.inf)))
    w = jnp.exp(-jnp.maximum(d2 - d2min, 0.0) / (2 * s * s)) * area * mask
    c0 = (w @ cen) / w.sum()
    (tri, mask) = win
    cen, area, avec = faces_data(tri)
    d2 = jnp.sum((cen - c0) ** 2, axis=1)
    w = jnp.exp(-d2 / (2 * s * s)) * mask
    cw = ((w * area) @ cen) / (w @ area)
    nvec = (jnp.exp(-d2 / (2 * (NORMAL_WINDOW * s) ** 2)) * mask) @ avec
    nu = nvec / jnp.linalg.norm(nvec)
    c = cw
    t = reference - (reference @ nu) * nu
    e1 = t / jnp.linalg.norm(t)
    e2 = jnp.cross(nu, e1)
    (tri, mask) = fit
    cen, area, _ = faces_data(tri)
    d = cen - c
    reach = CURVATURE_REACH * radius
    w = jnp.maximum(1.0 - jnp.sum(d * d, axis=1) / reach**2, 0.0) ** 2 * area * mask
    t2 = (d @ e1) ** 2 + (d @ e2) ** 2
    k = _paraboloid(w, t2, d @ nu)
    return jnp.concatenate([c, e1, e2, nu, k[None]])


@jax.jit
def frame_jacobian(near, win, fit, point, reference, radius):
    """d frame / d corners of :func:`frame_of_surface`: for each of near, win, fit
    an array (13, P, 3, 3)."""

    def f(tn, tw, tf):
        return frame_of_surface((tn, near[1]), (tw, win[1]), (tf, fit[1]), point, reference,
                                radius)  # fmt: skip

    return jax.jacrev(f, argnums=(0, 1, 2))(near[0], win[0], fit[0])


SUPPORT_BUCKET = 1024


def padded_corners(y, faces, idx):
    """(corners (P, 3, 3), mask (P,)) of faces ``idx``, padded to a multiple of
    ``SUPPORT_BUCKET`` rows with masked copies of the first face (few compiled shapes)."""
    n = max(1, -(-len(idx) // SUPPORT_BUCKET)) * SUPPORT_BUCKET
    full = np.full(n, idx[0] if len(idx) else 0, dtype=np.int64)
    full[: len(idx)] = idx
    mask = np.zeros(n)
    mask[: len(idx)] = 1.0
    return y[faces[full]], mask, full
