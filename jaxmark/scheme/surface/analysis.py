"""The blind analysis of a mesh with a key (Sections IV.A-C) as a function of the
SURFACE (``Params(analysis="surface")``), shared by the embedder and the detector.

``SurfaceAnalyzer`` holds what depends only on the connectivity (the analysed
component); ``Analyzer.analyze(X, streams)`` runs, for vertex positions X:

1. the normalization frame from the moments of the enclosed volume
   (:mod:`jaxmark.mesh.volume`);
2. the key's candidate patches, tried in order, until K are accepted: a local
   frame from area integrals of the surface (:mod:`jaxmark.scheme.surface.layout`), a
   chart that follows the surface's curvature and its connected region
   (:mod:`jaxmark.scheme.surface.charts`);
3. the coefficients by quadrature of the spheroidal height u over each patch's
   triangles, every quantity evaluated at each quadrature point from its own
   position (:mod:`jaxmark.scheme.surface.quadrature`).

No vertex count, degree, edge length or index reaches the coefficients: a new
tessellation of the same surface gives the same analysis up to quadrature
error. Every step is deterministic: the same positions and key give
bit-identical coefficients.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import numpy as np

from jaxmark.mesh.frame import Frame
from jaxmark.mesh.geometry import boundary_loops, connected_components, vertex_normals
from jaxmark.mesh.volume import (
    closing_structure,
    framed_volume,
    triangle_flips,
    volume_moments_jacobian,
)
from jaxmark.scheme.analysis import PatchError, largest_component
from jaxmark.scheme.keys import full_layout
from jaxmark.scheme.params import Params
from jaxmark.scheme.sampling import FramedMap, analysed_indices
from jaxmark.scheme.surface.charts import patch_faces
from jaxmark.scheme.surface.forks import (
    acceptance_margin,
    fold_margin,
    rejection_margin,
    separation_margin,
)
from jaxmark.scheme.surface.frame_derivative import frame_jacobian, padded_corners
from jaxmark.scheme.surface.layout import (
    PatchFrame,
    Surface,
    draw_candidates,
    face_adjacency,
    line_directions,
    line_start,
    place_frame,
    segment_distance,
)
from jaxmark.scheme.surface.quadrature import (
    JET_TAPER_LEVEL,
    patch_coefficients,
    patch_derivatives,
)
from jaxmark.scheme.surface.window import WINDOW_BATCH
from jaxmark.spheroidal.coordinates import cartesian_to_jacobi
from jaxmark.spheroidal.legendre import degrees_orders, n_coefs


class Patch(NamedTuple):
    """One accepted patch: its candidate id, key point and reference direction,
    local frame and faces."""

    candidate: int
    point: np.ndarray
    direction: np.ndarray
    reference: np.ndarray
    frame: PatchFrame
    faces: np.ndarray


class SurfaceAnalysis(NamedTuple):
    """What the analysis of one mesh with one key gives.

    Attributes:
        frame: the normalization frame.
        patch_ids: (K,) indices of the accepted candidates (they pick the rows
            of the key's watermark sequences).
        radii: (K,) L_M of the accepted patches.
        centres: (K, 3) centres in the normalized frame.
        coeffs: (K, (N_H+1)^2) coefficients; only n >= 1, n + m even are nonzero.
        maps: per patch, the derivative of its coefficients with respect to the
            vertices' u (None until :meth:`SurfaceAnalyzer.with_maps`).
        jacobi: (lam, phi, u) of the analysed vertices, each (n,), in the frame.
        patches: the accepted :class:`Patch` es.
        normalized: (n, 3) the analysed vertices in the normalized frame.
    """

    frame: Frame
    patch_ids: np.ndarray
    radii: np.ndarray
    centres: np.ndarray
    coeffs: np.ndarray
    maps: list | None
    jacobi: tuple
    patches: tuple
    normalized: np.ndarray


PATCH_SCALES = (1.0, 0.85, 0.7, 0.55, 0.4)
BOUNDARY_MARGIN = 0.1
"""A patch keeps its centre at least (1 + margin) L_M from the open boundary; one
within the margin band [(1 - margin) L_M, (1 + margin) L_M) skips its candidate."""


class Prepared(NamedTuple):
    """The key-independent part of an analysis (see :meth:`SurfaceAnalyzer.prepare`)."""

    frame: Frame
    normalized: np.ndarray
    surface: Surface
    jacobi: tuple
    covariance: np.ndarray


class SurfaceAnalyzer:
    """Connectivity-dependent parts of the analysis, built once per mesh.

    Only the largest connected component is analysed (and watermarked);
    ``self.vertices`` are its vertex indices in the mesh.
    """

    def __init__(self, n_vertices: int, faces: np.ndarray, params: Params):
        self.params = params
        self.vertices, self.faces = largest_component(n_vertices, faces)
        # The patch normal is the mean normal of the patch's own window, so it
        # follows a tilt of the patch and the tilt pair (n = 1, m = +-1) is a
        # gauge of the frame: the loop cannot move it within the budget and an
        # attack moves it with the normal's noise. It is left out (``keep`` picks
        # the quadrature's rows that are analysed).
        rows = analysed_indices(params.n_high)
        dn, dm = degrees_orders(params.n_high)
        self.keep = ~((dn[rows] == 1) & (np.abs(dm[rows]) == 1))
        self.rows = rows[self.keep]
        self.loops = loops = boundary_loops(self.faces)
        self.closing = closing_structure(len(self.vertices), self.faces, loops)
        self.labels = connected_components(len(self.vertices), self.faces)
        self.face_adjacency = face_adjacency(self.faces, len(self.vertices))
        self.boundary_edges = (
            np.concatenate([np.stack([lp, np.roll(lp, -1)], axis=1) for lp in loops])
            if loops
            else np.zeros((0, 2), dtype=np.int64)
        )

    def patch_coefficients(self, y, faces, frame) -> np.ndarray:
        """The analysed coefficients (those of ``self.rows``) of the patch of faces
        ``faces`` with patch frame ``frame``, on normalized positions y."""
        p = self.params
        full = patch_coefficients(y[self.faces[faces]], frame, p.n_high, p.taper)
        return full[self.keep]

    def frame_constraints(self, a: SurfaceAnalysis) -> np.ndarray:
        """(10, n): the derivatives of the enclosed volume's moments (the frame's
        data) with respect to the vertices' u; the embedder's step keeps them."""
        flip = triangle_flips(a.normalized, self.closing, self.labels)
        jac = volume_moments_jacobian(a.normalized, self.closing, flip)
        return np.einsum("qnd,nd->qn", jac, self.step_directions(a))

    def step_directions(self, a: SurfaceAnalysis) -> np.ndarray:
        """(n, 3) the direction the embedder moves each vertex along, in the
        normalized frame: the unit area-weighted vertex normal. This analysis sees
        the surface, not the vertices: a tangential move changes nothing, so the
        paper's direction of the spheroidal height u, nearly tangent wherever the
        surface is steep to the reference spheroid (a torus's top and inner rim),
        would need many times the distortion budget to move the coefficients."""
        return vertex_normals(a.normalized, self.faces)

    def prepare(self, x: np.ndarray) -> Prepared:
        """The key-independent part of the analysis of positions x (n, 3): the frame,
        the normalized surface and its spheroidal coordinates."""
        frame, cov = framed_volume(x, self.faces, self.loops, self.labels)
        y = frame.apply(np.asarray(x, dtype=np.float64))
        lam, phi, u = (np.asarray(a) for a in cartesian_to_jacobi(y, self.params.eps))
        surface = Surface(y, self.faces, self.face_adjacency)
        return Prepared(frame=frame, normalized=y, surface=surface,
                        jacobi=(lam, phi, u), covariance=cov)  # fmt: skip

    def _place(self, surface, cand, dirs, unit, flips=frozenset(), decisions=None, cache=None):
        """Try the candidates in order, each at the largest scale of ``PATCH_SCALES``
        where it can be placed, keeps ``min_centre_separation (r + r')`` from every
        accepted patch and stays off the open boundary; the accepted patches (at
        most K).

        Off the boundary means the centre's distance to the boundary polyline (exact,
        segment by segment: a function of the surface's boundary curve, which
        midpoint subdivision leaves as it is) is at least (1 + ``BOUNDARY_MARGIN``)
        L_M; within the margin band the candidate is skipped, at every scale. The
        earlier test, no boundary vertex among the patch's faces, depended on the
        faces: after midpoint subdivision a patch of the bunny and one of the tube
        took the next larger scale (their D_L 0.46 and 0.47, the mesh's 0.91 and
        0.87).

        Each candidate's scale is its own decision, so that an attack that flips one
        candidate's validity changes that patch (and at most the separation of later
        ones from it), not, as a scale shared by all patches did, the whole layout
        (the bunny under Taubin 2: one flipped candidate moved all seven, D_L 0.46).

        ``flips``: (candidate, scale) pairs whose outcome is turned the other way (a
        layout fork, :mod:`jaxmark.scheme.surface.forks`); ``decisions`` (a list, or
        None) receives (candidate, scale, accepted, margin) for every pair tried, the
        margin in units of :data:`~jaxmark.scheme.surface.forks.BANDS` (inf for a
        decision no band covers). ``cache`` (a dict, or None) keeps the lines' crossings
        and the windows' steps for the next layout of the same surface and key (they
        do not depend on which patches were accepted)."""
        p = self.params
        patches = []
        edges = surface.vertices[self.boundary_edges]  # (E, 2, 3)
        separation = [np.inf]  # the last centre test's separation margin

        def centre_test(c, r):
            """Why a centre c of radius r is skipped ("separation": too near an accepted
            patch; "boundary": its patch would reach the open boundary; "boundary
            band": within the margin band, skipped at every scale), or None. Tested
            before the patch's normal and curvature fit are computed."""
            separation[0] = np.inf
            for q in patches:
                ratio = np.linalg.norm(c - q.frame.centre) / (
                    p.min_centre_separation * (r + q.frame.radius)
                )
                separation[0] = min(separation[0], separation_margin(ratio))
            for q in patches:
                if np.linalg.norm(c - q.frame.centre) < p.min_centre_separation * (
                    r + q.frame.radius
                ):
                    return "separation"
            # A patch that reaches an open boundary has a truncated chart and a free
            # rim the volume's closing cones pin: on the relief plate two such patches
            # kept the loop at D_L 0.92 after 12 iterations.
            if len(edges):
                gap = segment_distance(c, edges) / r
                if gap < 1.0 - BOUNDARY_MARGIN:
                    return "boundary"
                if gap < 1.0 + BOUNDARY_MARGIN:
                    return "boundary band"
            return None

        cache = {} if cache is None else cache
        hits = cache.setdefault("hits", {})  # candidate -> its line's crossings (every scale)
        steps = cache.setdefault("steps", {})  # (candidate, scale) -> its window's centre steps
        n_scales = len(PATCH_SCALES)

        def hits_of(j):
            if j not in hits:
                hits[j] = surface.line_hits(cand.points[j], dirs[j])
            return hits[j]

        def radius(j, k):
            return cand.radii[j] * unit * PATCH_SCALES[k]

        def steps_of(j, k):
            """The window steps of candidate j at scale k. On a miss, the windows of the
            next ``WINDOW_BATCH`` (candidate, scale) pairs in the order they would be
            tried, from (j, k) on, are evaluated in one pass (speculatively: the
            loop below may stop before it needs them)."""
            if (j, k) not in steps:
                rows = []
                for jj in range(j, p.n_candidates):
                    for kk in range(k if jj == j else 0, n_scales):
                        c0 = line_start(
                            cand.points[jj], dirs[jj], cand.references[jj], radius(jj, kk),
                            hits_of(jj),
                        )  # fmt: skip
                        if not isinstance(c0, str) and (jj, kk) not in steps:
                            rows.append((jj, kk, c0))
                    if len(rows) >= WINDOW_BATCH:
                        break
                rows = rows[:WINDOW_BATCH]
                if not rows:
                    return None
                out = surface.window_steps(
                    np.array([c for _, _, c in rows]),
                    cand.points[[jj for jj, _, _ in rows]],
                    dirs[[jj for jj, _, _ in rows]],
                    np.array([radius(jj, kk) for jj, kk, _ in rows]),
                )
                for i, (jj, kk, _) in enumerate(rows):
                    steps[(jj, kk)] = tuple(a[i] for a in out)
            return steps.get((j, k))

        for j in range(p.n_candidates):
            for k in range(n_scales):
                report = {} if decisions is not None else None
                separation[0] = np.inf
                fr = place_frame(
                    surface,
                    cand.points[j],
                    dirs[j],
                    cand.references[j],
                    radius(j, k),
                    p.min_coherence,
                    hits_of(j),
                    centre_test,  # tested as soon as the centre is known
                    lambda j=j, k=k: steps_of(j, k),
                    report,
                )
                if fr == "boundary band":
                    break
                flip = (j, k) in flips
                if isinstance(fr, str):
                    if decisions is not None:
                        m = rejection_margin(fr, report, separation[0], p)
                        decisions.append((j, k, False, m))
                    if not flip:
                        continue
                    fr = place_frame(surface, cand.points[j], dirs[j], cand.references[j],
                                     radius(j, k), p.min_coherence, hits_of(j), None,
                                     lambda j=j, k=k: steps_of(j, k), None, True)  # fmt: skip
                    if isinstance(fr, str):
                        continue
                    faces, _ = patch_faces(surface, fr, np.inf)
                else:
                    faces, fold = patch_faces(surface, fr, p.surface_fold_ratio)
                    if decisions is not None:
                        m = fold_margin(fold, p.surface_fold_ratio)
                        if faces is not None:
                            m = min(m, acceptance_margin(report, separation[0], p))
                        decisions.append((j, k, faces is not None, m))
                    if flip:
                        faces = None if faces is not None else patch_faces(surface, fr, np.inf)[0]
                if faces is not None:
                    patches.append(Patch(j, cand.points[j], dirs[j], cand.references[j], fr, faces))
                    break
            if len(patches) == p.n_patches:
                break
        return patches

    def analyze(
        self,
        x,
        streams,
        require_all: bool = True,
        prepared=None,
        with_maps: bool = True,
        flips=frozenset(),
        decisions=None,
        cache=None,
    ) -> SurfaceAnalysis:
        """Analyse positions x (len(self.vertices), 3) with the key's streams.

        With ``require_all`` (embedding) fewer than ``params.patches_needed``
        placeable patches is an error (from there up to K, the placed ones are
        used); without it (detection of a possibly attacked mesh) the patches
        that could be placed are used, each keeping its own watermark row.
        ``prepared`` (from :meth:`prepare` on the same x) lets many keys share
        the key-independent work; ``with_maps`` also computes each patch's
        derivative map (the embedder's step needs it, detection not). ``flips`` and
        ``decisions``: a layout fork's turned decisions, and a list that receives
        every layout decision with its margin (:meth:`_place`); ``cache`` (a dict)
        shares the layout's windows and the patches' coefficients between analyses of
        the same positions and key.
        """
        p = self.params
        pr = self.prepare(x) if prepared is None else prepared
        cand = draw_candidates(streams, p.n_candidates, p.radius_min, p.radius_max)
        # L_M in units of the radius of K equal discs covering the unit sphere (the
        # frame maps a ball to the unit ball): a constant of the frame, not the
        # surface's area, which noise raises and smoothing lowers (each by about
        # 1%) and which every vertex moves, so that the radii would move with them.
        unit = np.sqrt(4.0 / p.n_patches)
        dirs = line_directions(cand.points, pr.covariance)
        patches = self._place(pr.surface, cand, dirs, unit, flips, decisions, cache)
        if len(patches) < (p.patches_needed if require_all else 1):
            raise PatchError(
                f"only {len(patches)} of {p.n_patches} patches could be placed on this mesh "
                f"(embedding needs {p.patches_needed}); "
                "try fewer patches (--patches) or a mesh with more surface detail"
            )
        y = pr.normalized
        done = {} if cache is None else cache.setdefault("coeffs", {})

        def coefficients(q):
            key = (q.candidate, q.frame.radius)
            if key not in done:
                done[key] = self.patch_coefficients(y, q.faces, q.frame)
            return done[key]

        coeffs = full_layout(
            [coefficients(q) for q in patches],
            self.rows,
            n_coefs(p.n_high),
        )
        a = SurfaceAnalysis(
            frame=pr.frame,
            patch_ids=np.array([q.candidate for q in patches], dtype=np.int64),
            radii=np.array([q.frame.radius for q in patches]),
            centres=np.array([q.frame.centre for q in patches]),
            coeffs=coeffs,
            maps=None,
            jacobi=pr.jacobi,
            patches=tuple(patches),
            normalized=y,
        )
        return self.with_maps(a) if with_maps else a

    def with_maps(self, a: SurfaceAnalysis) -> SurfaceAnalysis:
        """``a`` with each patch's derivative map (d coeffs[rows] = B @ du[columns])."""
        if a.maps is not None:
            return a
        dirs = self.step_directions(a)
        maps: list[FramedMap] = [self._patch_map(a.normalized, dirs, q) for q in a.patches]
        return a._replace(maps=maps)

    def _patch_map(self, y, dirs, q: Patch) -> FramedMap:
        """The derivative of a patch's coefficients with respect to the vertices' u,
        through the quadrature (the frame held) and through the patch frame, which
        follows the surface (:func:`~jaxmark.scheme.surface.frame_derivative.frame_of_surface`)."""
        p, f = self.params, self.faces
        # The maps only steer the loop's steps: the taper band unrefined (JET_TAPER_LEVEL).
        direct, g = patch_derivatives(
            y, f, q.faces, dirs, q.frame, p.n_high, p.taper, JET_TAPER_LEVEL
        )
        sets = [padded_corners(y, f, idx) for idx in q.frame.support]
        jacs = frame_jacobian(
            *[jax.device_put((t, m, dirs[f[full]])) for t, m, full in sets],
            jax.device_put(q.point),
            jax.device_put(q.direction),
            jax.device_put(q.reference),
            q.frame.radius,
        )
        # Scatter the corners' derivatives (along d x / d u) onto their vertices.
        corner_v = np.concatenate([f[full].ravel() for _, _, full in sets])
        per_corner = np.concatenate([np.asarray(j).reshape(13, -1) for j in jacs], axis=1)
        local, inv = np.unique(corner_v, return_inverse=True)
        tu = np.stack([np.bincount(inv, weights=row, minlength=len(local)) for row in per_corner])
        return FramedMap(
            direct_columns=direct.columns,
            direct=direct.matrix[self.keep],
            frame_columns=local,
            g=g[self.keep],
            tu=tu,
        )
