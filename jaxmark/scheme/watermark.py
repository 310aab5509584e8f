"""The public embed / detect API (Sections IV.D-E) on :class:`~jaxmark.mesh.io.Mesh`.

>>> import jaxmark
>>> v, f = jaxmark.bumpy_blob(subdivisions=4)
>>> mesh = jaxmark.Mesh(vertices=v, faces=f)
>>> params = jaxmark.Params(n_patches=3, n_high=8)
>>> marked = jaxmark.embed(mesh, "my secret", params)
>>> det = jaxmark.detect(marked, "my secret", params)
>>> bool(det.watermarked), det.d_low > 0.99
(True, True)
>>> bool(jaxmark.detect(marked, "another key", params).watermarked)
False
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from jaxmark.mesh.mesh_type import Mesh
from jaxmark.mesh.weld import analysis_faces
from jaxmark.scheme.analysis import Analyzer
from jaxmark.scheme.bands import band_masks
from jaxmark.scheme.companding import detector_coefficients, weight_cap
from jaxmark.scheme.detection_ratio import quantization_residuals
from jaxmark.scheme.embedder import EmbedTrace, closed_loop, ratios, strengths, watermarks
from jaxmark.scheme.keys import KeyStreams, key_streams
from jaxmark.scheme.params import Params
from jaxmark.scheme.tail import threshold_for_pfa_saddlepoint


@dataclass(frozen=True)
class Detection:
    """The detector's verdict on one mesh for one key.

    Attributes:
        d_low, d_high: the detection ratios D_L (degrees 1..N_L) and D_H
            (N_L+1..N_H), eq. 59; NaN where no coefficient passed t_min.
        pfa_low, pfa_high: the analytic false-alarm probabilities P(D >= d | H0):
            the saddlepoint (Lugannani-Rice) tail of the weighted sum of the v,
            each distributed as for a uniform position within its asymmetric
            cell (mean 1/2 + ~c/2); within 3% of Monte Carlo from 1e-1 to 1e-4,
            where the paper's Gaussian overstates 1e-3 by up to 4x.
        log10_pfa_low, log10_pfa_high: the same in log10, exact far into the tail.
        threshold_low: the threshold on D_L for ``params.pfa`` (saddlepoint).
        sigma_low, sigma_high: the H0 standard deviations of D_L and D_H given the
            weights |u'| (Appendix C), which set the thresholds.
        watermarked: pfa_low <= params.pfa (equivalently d_low >= threshold_low).
        n_low, n_high: coefficients in S_L and S_H (eq. 62).
        n_patches: patches placed on the mesh.
        n_layouts: the layouts the detection tried (``Params.layout_forks``; 1 for
            one layout). With more, the fields are the best layout's (largest D_L),
            its false-alarm probabilities multiplied by n_layouts (the union bound)
            and its threshold the one for ``params.pfa / n_layouts``.
    """

    d_low: float
    d_high: float
    pfa_low: float
    pfa_high: float
    log10_pfa_low: float
    log10_pfa_high: float
    threshold_low: float
    sigma_low: float
    sigma_high: float
    watermarked: bool
    n_low: int
    n_high: int
    n_patches: int
    n_layouts: int = 1

    def as_dict(self) -> dict:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


_ANALYZERS: OrderedDict = OrderedDict()
_ANALYZER_CACHE_SIZE = 4


def analyzer_for(n_vertices: int, faces, params: Params) -> Analyzer:
    """The :class:`Analyzer` of a connectivity, reused across calls.

    An Analyzer depends only on the faces, the vertex count and the parameters
    (its smoothing operator is factorized once); detecting many suspects of the
    same connectivity, or detecting right after embedding, skips that work.
    Keyed by a SHA-256 of the face array, so a different connectivity never
    gets another's analyzer; the last ``_ANALYZER_CACHE_SIZE`` are kept.
    """
    faces = np.ascontiguousarray(faces, dtype=np.int64)
    digest = hashlib.sha256(faces.tobytes()).hexdigest()
    key = (int(n_vertices), faces.shape, digest, params)
    a = _ANALYZERS.get(key)
    if a is None:
        if params.analysis == "surface":
            from jaxmark.scheme.surface import SurfaceAnalyzer

            a = SurfaceAnalyzer(n_vertices, faces, params)
        else:
            a = Analyzer(n_vertices, faces, params)
        _ANALYZERS[key] = a
        while len(_ANALYZERS) > _ANALYZER_CACHE_SIZE:
            _ANALYZERS.popitem(last=False)
    else:
        _ANALYZERS.move_to_end(key)
    return a


def _streams(key) -> KeyStreams:
    return key if isinstance(key, KeyStreams) else key_streams(key)


def _check_mesh(mesh) -> Mesh:
    if not isinstance(mesh, Mesh):
        raise TypeError(f"expected a jaxmark.Mesh, got {type(mesh).__name__}")
    return mesh


def embed(
    mesh: Mesh,
    key,
    params: Params | None = None,
    *,
    callback: Callable[[str], None] | None = None,
    return_trace: bool = False,
):
    """Watermark ``mesh`` with ``key`` (a secret str/bytes/int or KeyStreams).

    Returns a Mesh with the same faces, vertex order and attributes; only the
    vertices of the largest connected component move (unreferenced vertices
    and other components are left as they are). The analysis sees the surface
    (:func:`~jaxmark.mesh.weld.analysis_faces`): corners at one position welded
    (an STL soup, vertices split along UV seams) and the winding made
    consistent; every copy of a corner moves with it. With ``return_trace``
    also the closed loop's :class:`EmbedTrace`.
    """
    mesh = _check_mesh(mesh)
    params = Params() if params is None else params
    streams = _streams(key)
    faces, rep = analysis_faces(mesh.vertices, mesh.faces)
    analyzer = analyzer_for(mesh.n_vertices, faces, params)
    x0 = np.array(mesh.vertices[analyzer.vertices])
    x, trace = closed_loop(analyzer, x0, streams, verbose=callback)
    out = np.array(mesh.vertices)
    out[analyzer.vertices] = x
    marked = mesh.with_vertices(out[rep])
    return (marked, trace) if return_trace else marked


def detection_from_coeffs(coeffs, patch_ids, streams, params: Params) -> Detection:
    """The verdict from analysed coefficients (K, n_coef) and the patches' candidate ids."""
    w = watermarks(streams, params)[np.asarray(patch_ids)]
    s = ratios(coeffs, w, params)
    c = strengths(params)
    h = np.asarray(detector_coefficients(coeffs, params))  # what the lattice sees
    in_lattice = np.asarray(quantization_residuals(h, w, c, params.t_min)[3])
    low, _ = band_masks(params.n_high, params.n_low, params.n_high)
    s_low = in_lattice & low[None, :]
    thr = (
        float(
            threshold_for_pfa_saddlepoint(
                params.pfa, np.minimum(np.abs(h), weight_cap(params)), s_low, c[None, :]
            )
        )
        if s_low.any()
        else math.nan
    )
    d_low = float(s.d_low)
    return Detection(
        d_low=d_low,
        d_high=float(s.d_high),
        pfa_low=float(s.pfa_low),
        pfa_high=float(s.pfa_high),
        log10_pfa_low=float(s.log10_pfa_low),
        log10_pfa_high=float(s.log10_pfa_high),
        threshold_low=thr,
        sigma_low=float(s.sigma_low),
        sigma_high=float(s.sigma_high),
        # The verdict is the stated Pfa against the requested one (the same as
        # d_low >= threshold_low, the tail being monotone in d).
        watermarked=bool(not math.isnan(d_low) and s.log10_pfa_low <= math.log10(params.pfa)),
        n_low=int(s.n_low_used),
        n_high=int(s.n_high_used),
        n_patches=len(patch_ids),
    )


def forked_detection(analyses, streams, params: Params) -> Detection:
    """The verdict over several layouts of one suspect (:mod:`jaxmark.scheme.surface.forks`):
    the layout with the largest D_L, its false-alarm probabilities times the number of
    layouts M (capped at 1) and its threshold for ``params.pfa / M``."""
    m = len(analyses)
    if m == 1:
        return detection_from_coeffs(analyses[0].coeffs, analyses[0].patch_ids, streams, params)
    raw = [detection_from_coeffs(a.coeffs, a.patch_ids, streams, params) for a in analyses]
    best = max(range(m), key=lambda i: -math.inf if math.isnan(raw[i].d_low) else raw[i].d_low)
    a = analyses[best]
    d = detection_from_coeffs(a.coeffs, a.patch_ids, streams, params.replace(pfa=params.pfa / m))
    lm = math.log10(m)
    lo, hi = min(0.0, d.log10_pfa_low + lm), min(0.0, d.log10_pfa_high + lm)
    return dataclasses.replace(
        d,
        pfa_low=min(1.0, d.pfa_low * m),
        pfa_high=min(1.0, d.pfa_high * m),
        log10_pfa_low=lo,
        log10_pfa_high=hi,
        watermarked=bool(not math.isnan(d.d_low) and lo <= math.log10(params.pfa)),
        n_layouts=m,
    )


def detect(mesh: Mesh, key, params: Params | None = None) -> Detection:
    """Blind detection: analyse ``mesh`` with ``key`` and test for the mark (on the
    surface its faces describe, as :func:`embed` analyses it)."""
    mesh = _check_mesh(mesh)
    params = Params() if params is None else params
    streams = _streams(key)
    analyzer = analyzer_for(mesh.n_vertices, analysis_faces(mesh.vertices, mesh.faces)[0], params)
    if params.layout_forks:
        from jaxmark.scheme.surface.forks import fork_analyses

        x = np.array(mesh.vertices[analyzer.vertices])
        return forked_detection(fork_analyses(analyzer, x, streams, params), streams, params)
    weighted = params.detector == "weighted"
    a = analyzer.analyze(
        np.array(mesh.vertices[analyzer.vertices]), streams, require_all=False, with_maps=weighted
    )
    if weighted:  # opt-in: D_L's votes weighed by their reliability
        from jaxmark.scheme.reliability import weighted_detection

        return weighted_detection(analyzer, a, streams, params)
    return detection_from_coeffs(a.coeffs, a.patch_ids, streams, params)


__all__ = [
    "Detection",
    "EmbedTrace",
    "analyzer_for",
    "detect",
    "detection_from_coeffs",
    "embed",
    "forked_detection",
]
