"""The blind analysis of a mesh with a key (Sections IV.A-C), shared by the
embedder and the detector.

``Analyzer`` holds what depends only on the connectivity (the analysed
component, the hole filling, the smoothing operator); ``Analyzer.analyze(X,
streams)`` runs, for vertex positions X of that connectivity:

1. smoothing of the hole-filled copy, the normalization frame from it (IV.A);
2. heat-geodesic precomputation on the smoothed normalized copy;
3. the key's candidate patches, tried in order, until K charts are accepted (IV.B);
4. the spheroidal heights u of the ORIGINAL normalized vertices (eq. 28) and
   each patch's linear map B, so that its coefficients are B @ u (IV.C).

Every step is deterministic: the same positions and key give bit-identical
coefficients.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from jaxmark.mesh.frame import Frame, normalization_frame
from jaxmark.mesh.geodesics import HeatGeodesics
from jaxmark.mesh.geometry import connected_components, face_normals_areas
from jaxmark.mesh.holes import fill_holes
from jaxmark.mesh.smoothing import Smoother
from jaxmark.scheme.charts import build_chart
from jaxmark.scheme.keys import full_layout
from jaxmark.scheme.layout import RayCaster, draw_candidates
from jaxmark.scheme.params import Params
from jaxmark.scheme.sampling import PatchMap, analysed_indices, patch_coefficients, patch_map
from jaxmark.spheroidal.coordinates import cartesian_to_jacobi
from jaxmark.spheroidal.legendre import n_coefs


class Analysis(NamedTuple):
    """What the analysis of one mesh with one key gives.

    Attributes:
        frame: the normalization frame (from the smoothed copy).
        patch_ids: (K,) indices of the accepted candidates (they pick the rows
            of the key's watermark sequences).
        radii: (K,) L_M of the accepted patches.
        centres: (K, 3) centres on the smoothed normalized mesh.
        coeffs: (K, (N_H+1)^2) coefficients; only n >= 1, n + m even are nonzero.
        maps: per patch, the linear map from u to its coefficients (None when the
            analysis was run without them: see :meth:`Analyzer.with_maps`).
        jacobi: (lam, phi, u) of the analysed vertices, each (n,), in the frame.
        smoothed: (n_filled, 3) the smoothed normalized copy (filled mesh).
        charts: the accepted patches' charts.
    """

    frame: Frame
    patch_ids: np.ndarray
    radii: np.ndarray
    centres: np.ndarray
    coeffs: np.ndarray
    maps: list
    jacobi: tuple
    smoothed: np.ndarray
    charts: tuple = ()


PATCH_SCALES = (1.0, 0.85, 0.7)


class Prepared(NamedTuple):
    """The key-independent part of an analysis (see :meth:`Analyzer.prepare`)."""

    frame: Frame
    smoothed: np.ndarray
    normals: np.ndarray
    areas: np.ndarray
    geodesics: HeatGeodesics
    rays: object
    jacobi: tuple


class PatchError(ValueError):
    """Fewer patches could be placed than the scheme needs."""


def largest_component(n_vertices: int, faces: np.ndarray):
    """(vertex indices in the mesh, faces re-indexed to them) of the largest connected
    component (by faces), which the scheme analyses and marks; a :class:`PatchError`
    (a ValueError) when it has fewer than 200 vertices: no patch can be placed."""
    faces = np.asarray(faces, dtype=np.int64)
    labels = connected_components(n_vertices, faces)
    face_label = labels[faces[:, 0]]
    main = np.bincount(face_label).argmax()
    keep_faces = faces[face_label == main]
    vertices = np.unique(keep_faces)
    remap = np.full(n_vertices, -1, dtype=np.int64)
    remap[vertices] = np.arange(len(vertices))
    if len(vertices) < 200:
        raise PatchError(
            f"mesh has {len(vertices)} vertices in its largest component; "
            "the scheme needs at least 200"
        )
    return vertices, remap[keep_faces]


class Analyzer:
    """Connectivity-dependent parts of the analysis, built once per mesh.

    Args:
        n_vertices: vertex count of the mesh (unreferenced vertices included).
        faces: (m, 3) faces.
        params: the scheme's parameters.

    Only the largest connected component is analysed (and watermarked);
    ``self.vertices`` are its vertex indices in the mesh.
    """

    def __init__(self, n_vertices: int, faces: np.ndarray, params: Params):
        self.params = params
        self.vertices, self.faces = largest_component(n_vertices, faces)
        self.fill = fill_holes(len(self.vertices), self.faces)
        self.smoother = Smoother(self.fill.n_vertices, self.fill.faces, params.smoothing)
        self.rows = analysed_indices(params.n_high)

    def prepare(self, x: np.ndarray) -> Prepared:
        """The key-independent part of the analysis of positions x (n, 3): smoothing,
        frame, heat-geodesic factorization, ray caster, spheroidal coordinates."""
        p = self.params
        smooth = self.smoother(self.fill.lift @ x)
        frame = normalization_frame(smooth, self.fill.faces)
        y = frame.apply(smooth)
        normals, areas = face_normals_areas(y, self.fill.faces)
        lam, phi, u = (np.asarray(a) for a in cartesian_to_jacobi(frame.apply(x), p.eps))
        try:
            geodesics = HeatGeodesics(y, self.fill.faces, p.heat_time)
        except ValueError as exc:
            # Seen on rare attacked meshes (slivers after simplification): no chart can
            # be built, so no patch can be placed; detection reports that as a miss.
            raise PatchError(f"no patch can be placed: {exc}") from exc
        return Prepared(
            frame=frame,
            smoothed=y,
            normals=normals,
            areas=areas,
            geodesics=geodesics,
            rays=RayCaster(y, self.fill.faces),
            jacobi=(lam, phi, u),
        )

    def _place(self, pr, cand, unit):
        """Try the candidates in order; (candidate ids, charts) of the accepted ones."""
        p = self.params
        y = pr.smoothed
        ids, charts = [], []
        for j in range(p.n_candidates):
            hit = pr.rays.first_hit(cand.directions[j])
            if hit is None:
                continue
            face, bary, _ = hit
            centre = bary @ y[self.fill.faces[face]]
            r = cand.radii[j] * unit
            if any(
                np.linalg.norm(centre - c.centre) < p.min_centre_separation * (r + c.radius)
                for c in charts
            ):
                continue
            ref_point = self._reference_point(pr, cand.directions[j], cand.references[j], centre, r)
            if ref_point is None:
                continue
            chart = build_chart(
                y, self.fill.faces, pr.normals, pr.areas, pr.geodesics, face, bary, r,
                ref_point, p.fold_ratio,
            )  # fmt: skip
            if chart is None:
                continue
            ids.append(j)
            charts.append(chart)
            if len(charts) == p.n_patches:
                break
        return ids, charts

    def _reference_point(self, pr, direction, reference, centre, radius):
        """The key's zero-angle point: the first hit of the centre's ray tilted toward
        ``reference`` by about radius / 2 along the surface; None on a miss."""
        t = reference - (reference @ direction) * direction
        nt = np.linalg.norm(t)
        if nt < 1e-9:
            return None
        angle = 0.5 * radius / max(np.linalg.norm(centre), 1e-9)
        d = np.cos(angle) * direction + np.sin(angle) * t / nt
        hit = pr.rays.first_hit(d)
        if hit is None:
            return None
        face, bary, _ = hit
        return bary @ pr.smoothed[self.fill.faces[face]]

    def analyze(
        self, x, streams, require_all: bool = True, prepared=None, with_maps: bool = True
    ) -> Analysis:
        """Analyse positions x (len(self.vertices), 3) with the key's streams.

        With ``require_all`` (embedding) fewer than ``params.patches_needed``
        placeable patches is an error (from there up to K, the placed ones are
        used); without it (detection of a possibly attacked mesh) the patches
        that could be placed are used, each keeping its own watermark row.
        ``prepared`` (from :meth:`prepare` on the same x) lets many keys share
        the key-independent work. The coefficients come from the reduced face
        quadrature (:func:`patch_coefficients`) in either case; ``with_maps``
        also assembles each patch's B (the embedder needs it, detection not),
        which costs about five times as much.
        """
        p = self.params
        pr = self.prepare(x) if prepared is None else prepared
        y = pr.smoothed
        cand = draw_candidates(streams, p.n_candidates, p.radius_min, p.radius_max)
        # L_M in units of the radius of K equal discs covering the smoothed surface.
        unit = np.sqrt(pr.areas.sum() / (np.pi * p.n_patches))
        # Where K patches do not fit (thin shapes: the horse), the same candidates are
        # tried again with all radii scaled down; embedding and detection follow the
        # same sequence, and detection falls back to the first scale's partial layout.
        first = None
        for scale in PATCH_SCALES:
            ids, charts = self._place(pr, cand, unit * scale)
            if len(charts) == p.n_patches:
                break
            first = first or (ids, charts)
        else:
            ids, charts = first
        if len(charts) < (p.patches_needed if require_all else 1):
            raise PatchError(
                f"only {len(charts)} of {p.n_patches} patches could be placed on this mesh "
                f"(embedding needs {p.patches_needed})"
            )
        u = pr.jacobi[2]
        u_filled = self.fill.lift @ u
        coeffs = full_layout(
            [patch_coefficients(c, self.fill.faces, u_filled, p.n_high, p.taper) for c in charts],
            self.rows,
            n_coefs(p.n_high),
        )
        a = Analysis(
            frame=pr.frame,
            patch_ids=np.array(ids),
            radii=np.array([c.radius for c in charts]),
            centres=np.array([c.centre for c in charts]),
            coeffs=coeffs,
            maps=None,
            jacobi=pr.jacobi,
            smoothed=y,
            charts=tuple(charts),
        )
        return self.with_maps(a) if with_maps else a

    def frame_constraints(self, a: Analysis) -> None:
        """Rows the embedder's step must keep fixed: none. The frame comes from the
        smoothed copy, which follows about 30% of a displacement, and the paper's
        loop lets it (the surface analysis returns the volume moments' rows)."""
        return None

    def step_directions(self, a: Analysis) -> None:
        """The direction the embedder moves each vertex along: ``None``, the paper's
        d x / d u of the reference spheroid (the analysed function is u itself, at
        the vertices; the surface analysis returns the vertex normals)."""
        return None

    def with_maps(self, a: Analysis) -> Analysis:
        """``a`` with each patch's linear map B (coeffs[rows] = B @ u[columns])."""
        if a.maps is not None:
            return a
        p = self.params
        maps: list[PatchMap] = [
            patch_map(chart, self.fill.faces, self.fill.lift, p.n_high, p.taper)
            for chart in a.charts
        ]
        return a._replace(maps=maps)
