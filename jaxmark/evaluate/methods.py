"""The watermarking methods the evaluation measures, behind one :class:`Method` protocol.

A method embeds a trial's key into a mesh, detects with one key (the right key
on the attacked marked mesh, and on the attacked unmarked mesh), detects with
many keys on one mesh (the wrong keys of H0), and scores a batch of random
watermarks or payloads against the right key's detection (the batch H0). The
harness (:mod:`jaxmark.evaluate.trials`) runs every method through the same two
job functions; what differs lives here:

* :class:`SpheroidalMethod`: jaxmark's scheme (:mod:`jaxmark.scheme`). Its
  statistic is D_L, its Pfa the detector's own (the saddlepoint tail of
  :func:`jaxmark.scheme.embedder.ratios`); many keys on one mesh share the
  key-independent part of the analysis (``Analyzer.prepare``); the batch H0 is B
  random watermark sequences against the right key's patches
  (:func:`batch_detection_ratio`, :func:`batch_log10_pfa`).
* :class:`ChoMethod`: a multi-bit baseline of :mod:`jaxmark.baselines` (Cho,
  Prost and Jung 2007). Its statistic, stored as ``d_low`` so that the summary
  treats every method alike, is the correlation of the extracted and the
  embedded bits (``2 matches / n - 1``), its Pfa the binomial tail; the batch H0
  is B random payloads against the right key's extraction.

:data:`METHODS` names them (``jaxmark evaluate --method``); :func:`method_for`
gives a job's adapter.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Any, ClassVar, Protocol

import jax
import numpy as np

from jaxmark.baselines import (
    BaselineMethod,
    ChoWarning,
    cho_key,
    default_payload,
    detection_from_bits,
    get_method,
    log10_pfa_batch,
)
from jaxmark.evaluate.seeds import raw_key
from jaxmark.evaluate.store import DEFAULT_METHOD
from jaxmark.mesh.mesh_type import Mesh
from jaxmark.mesh.weld import analysis_faces
from jaxmark.scheme import watermark as scheme
from jaxmark.scheme.analysis import PatchError
from jaxmark.scheme.batch_detection import batch_detection_ratio
from jaxmark.scheme.companding import detector_coefficients, weight_cap
from jaxmark.scheme.embedder import ratios, strengths
from jaxmark.scheme.h0_sequences import random_watermarks
from jaxmark.scheme.keys import key_streams
from jaxmark.scheme.params import Params
from jaxmark.scheme.surface import fork_analyses

__all__ = [
    "DEFAULT_METHOD",
    "MAX_KEY_ATTEMPTS",
    "METHODS",
    "ChoMethod",
    "Method",
    "Outcome",
    "SpheroidalMethod",
    "as_mesh",
    "baseline_embed_role",
    "batch_log10_pfa",
    "check_methods",
    "embed_role",
    "method_for",
]

#: The methods ``jaxmark evaluate --method`` knows: the scheme and the baselines.
METHODS = (DEFAULT_METHOD, "cho-mean", "cho-variance")

#: Trial keys tried at most per embedding (the scheme refuses a key whose patches
#: cannot all be placed on the original mesh).
MAX_KEY_ATTEMPTS = 8


def check_methods(methods) -> tuple[str, ...]:
    """``methods`` as a tuple without repeats; ValueError for an unknown or empty list."""
    out = tuple(dict.fromkeys(str(m).strip() for m in methods if str(m).strip()))
    if not out:
        raise ValueError("no method given")
    bad = [m for m in out if m not in METHODS]
    if bad:
        raise ValueError(f"unknown method {bad[0]!r}; choose from {', '.join(METHODS)}")
    return out


def embed_role(strength: float) -> str:
    """The role of the scheme's embedding record at strength c: ``"embed c=0.01"``."""
    return f"embed c={strength:g}"


def baseline_embed_role(alpha: float) -> str:
    """The role of a baseline's embedding record at strength alpha: ``"embed alpha=0.05"``."""
    return f"embed alpha={alpha:g}"


def as_mesh(vertices, faces) -> Mesh:
    """A :class:`~jaxmark.mesh.io.Mesh` of plain arrays (checked as every Mesh is)."""
    return Mesh(vertices=np.asarray(vertices), faces=np.asarray(faces))


@dataclass(frozen=True)
class Outcome:
    """One detection: its stored ``fields`` (NaN figures and no verdict when it failed),
    the ``error`` that made it fail (None), and the ``evidence`` that
    :meth:`Method.score` scores random sequences against (None when failed)."""

    fields: dict
    error: str | None = None
    evidence: Any = None


class Method(Protocol):
    """What the harness needs of a watermarking method (see the module docstring).

    Attributes:
        name: the method's name in :data:`METHODS` and in the records.
        max_key_attempts: trial keys tried per embedding (keys ``attempt`` 0, 1, ...).
        key_refused: the exceptions of :meth:`embed` that mean "try the next key".
        key_lists: the fields of the wrong-key record, one list entry per key.
        times_preparation: whether :meth:`prepare` does work worth its own timing
            (``prepare_s`` in the H1 record).
    """

    name: str
    max_key_attempts: int
    key_refused: tuple[type[BaseException], ...]
    key_lists: tuple[str, ...]
    times_preparation: bool

    def embed_role(self, strength: float) -> str:
        """The role of the embedding record at ``strength``."""
        ...

    def key(self, secret):
        """The method's key material for a trial secret (derived once per trial)."""
        ...

    def embed(self, mesh: Mesh, secret: str, strength: float) -> tuple[Mesh, dict]:
        """The marked mesh and the method's fields of the embedding record."""
        ...

    def prepare(self, vertices, faces):
        """The key-independent part of detection on one (attacked) mesh; its errors
        fail the job."""
        ...

    def detect(self, prepared, key) -> Outcome:
        """Detection with one key on a prepared mesh."""
        ...

    def detect_many(self, prepared, raw_keys) -> tuple[list[dict], dict]:
        """The fields of a detection per raw threefry key (the wrong keys) on a prepared
        mesh, and the extra fields of their record."""
        ...

    def detect_mesh(self, vertices, faces, key) -> Outcome:
        """Detection with one key from scratch, as the method's public API does it."""
        ...

    def score(self, outcome: Outcome, n: int, seed: int) -> tuple[np.ndarray, np.ndarray, dict]:
        """Statistic and log10 Pfa of ``n`` random sequences (drawn from ``seed``)
        against the evidence of ``outcome``, and the extra fields of their record."""
        ...


# ---------------------------------------------------------------------------
# The spheroidal scheme
# ---------------------------------------------------------------------------

_DETECTION_FIELDS = ("d_low", "d_high", "log10_pfa_low", "log10_pfa_high", "sigma_low",
                     "threshold_low", "watermarked", "n_low", "n_high", "n_patches")  # fmt: skip


def _detection_fields(det) -> dict:
    """The stored fields of a Detection; for a failed one (None) D = NaN, no verdict."""
    if det is None:
        out = dict.fromkeys(_DETECTION_FIELDS, math.nan)
        out.update(watermarked=False, n_low=0, n_high=0, n_patches=0)
        return out
    d = det.as_dict()
    return {k: d.get(k, math.nan) for k in _DETECTION_FIELDS}


def batch_log10_pfa(coeffs, rw, params: Params, block: int = 1024) -> np.ndarray:
    """Analytic log10 Pfa of each batch sequence's D_L, exactly as the detector states it.

    Args:
        coeffs: (K, n_coef) the right key's patch coefficients.
        rw: the :class:`RandomWatermarks` of the B sequences.
        params: the scheme's parameters.
        block: sequences materialized at a time ((block, K, n_coef) floats).

    Each sequence's statistics come from the detector's own
    :func:`jaxmark.scheme.embedder.ratios` (vmapped over the sequences), so its
    Pfa has its own sigma (the coefficients with |u'(1 - c w)| >= t_min) and
    the detector's H0 mean. Returns (B,) float64; 0 (Pfa = 1) for an empty band.
    """
    coeffs = np.asarray(coeffs, dtype=np.float64)
    # vmap, not jit: the inner detection_ratio is jitted and cached by shape, and the
    # detector's H0 mean (a Python float from params) stays concrete.
    fn = jax.vmap(lambda w: ratios(coeffs, w, params).log10_pfa_low)
    out = np.empty(len(rw))
    for start in range(0, len(rw), block):
        stop = min(start + block, len(rw))
        out[start:stop] = np.asarray(fn(rw.materialize(start, stop)))
    return out


@dataclass(frozen=True)
class _Prepared:
    """The scheme's analysis of one mesh up to the key: analyzer, positions, Prepared."""

    analyzer: Any
    x: np.ndarray
    prepared: Any


@dataclass(frozen=True)
class SpheroidalMethod:
    """jaxmark's scheme with ``params`` behind :class:`Method`.

    Embedding uses ``params.replace(strength=c)``; a key whose patches cannot all be
    placed is refused (PatchError) and the next trial key is tried. Detection on a
    prepared mesh is exactly what ``detect`` does (``Analyzer.prepare`` once,
    ``analyze`` per key); a key that places no patch is a failed detection.
    """

    params: Params
    name: ClassVar[str] = DEFAULT_METHOD
    max_key_attempts: ClassVar[int] = MAX_KEY_ATTEMPTS
    key_refused: ClassVar[tuple[type[BaseException], ...]] = (PatchError,)
    key_lists: ClassVar[tuple[str, ...]] = ("d_low", "d_high", "log10_pfa_low", "n_patches")
    times_preparation: ClassVar[bool] = True

    def embed_role(self, strength: float) -> str:
        return embed_role(strength)

    def key(self, secret):
        return key_streams(secret)

    def embed(self, mesh, secret, strength):
        params = self.params.replace(strength=strength)
        marked, trace = scheme.embed(mesh, secret, params, return_trace=True)
        fields = {"iterations": len(trace.d_low) - 1, "d_low": trace.d_low[-1],
                  "d_high": trace.d_high[-1]}  # fmt: skip
        return marked, fields

    def prepare(self, vertices, faces):
        # The analyzer ``params.analysis`` names, as ``detect`` uses it (the smoothed
        # analyzer here would detect a surface-analysis mark at chance). A suspect that
        # cannot be analysed at all (fewer than 200 vertices left after 97.5%
        # simplification, no chart) is a failed detection for every key, as a key that
        # places no patch is: its PatchError is kept and raised by each detection.
        try:
            welded = analysis_faces(vertices, faces)[0]  # as ``detect`` analyses it
            an = scheme.analyzer_for(len(vertices), welded, self.params)
            x = np.array(np.asarray(vertices)[an.vertices])
            return _Prepared(an, x, an.prepare(x))
        except PatchError as exc:
            return _Prepared(None, None, exc)

    def _detect(self, prepared: _Prepared, streams):
        if prepared.analyzer is None:
            raise prepared.prepared
        if self.params.layout_forks:  # the evidence: every layout tried
            analyses = fork_analyses(prepared.analyzer, prepared.x, streams, self.params,
                                     prepared.prepared)  # fmt: skip
            return analyses, scheme.forked_detection(analyses, streams, self.params)
        a = prepared.analyzer.analyze(prepared.x, streams, require_all=False,
                                      prepared=prepared.prepared, with_maps=False)  # fmt: skip
        return a, scheme.detection_from_coeffs(a.coeffs, a.patch_ids, streams, self.params)

    def detect(self, prepared, key) -> Outcome:
        try:
            a, det = self._detect(prepared, key)
        except PatchError as exc:
            return Outcome(_detection_fields(None), f"PatchError: {exc}")
        return Outcome(_detection_fields(det), None, a)

    def detect_many(self, prepared, raw_keys):
        rows, errors = [], 0
        for raw in raw_keys:
            try:
                rows.append(_detection_fields(self._detect(prepared, key_streams(raw))[1]))
            except PatchError:
                rows.append(_detection_fields(None))
                errors += 1
        return rows, {"n_patch_errors": errors}

    def detect_mesh(self, vertices, faces, key) -> Outcome:
        try:
            det = scheme.detect(as_mesh(vertices, faces), key, self.params)
        except PatchError as exc:
            return Outcome(_detection_fields(None), f"PatchError: {exc}")
        return Outcome(_detection_fields(det))

    def score(self, outcome, n, seed):
        a, p = outcome.evidence, self.params
        if isinstance(a, list):
            return self._score_forks(a, n, seed)
        extra = {"n_patches": 0 if a is None else len(a.patch_ids)}
        if a is None or n == 0:
            return np.zeros(0), np.zeros(0), extra
        rw = random_watermarks(raw_key(seed), n, a.coeffs.shape[0], p.n_high)
        h = detector_coefficients(a.coeffs, p)  # what the lattice sees
        d, _ = batch_detection_ratio(
            h, rw, strengths(p), p.t_min, p.n_low, p.n_high, weight_cap=weight_cap(p)
        )
        return np.asarray(d), batch_log10_pfa(a.coeffs, rw, p), extra

    def _score_forks(self, analyses, n, seed):
        """H0 sequences against a forked detection, as ``detect`` judges it: each
        sequence gives every distinct patch (candidate, radius) of the layouts one
        random row, each layout's D_L uses its patches' rows, and the sequence's D_L is
        the largest over the layouts, its log10 Pfa that layout's plus log10 M."""
        p = self.params
        extra = {"n_patches": len(analyses[0].patch_ids), "n_layouts": len(analyses)}
        if n == 0:
            return np.zeros(0), np.zeros(0), extra
        union: dict = {}
        for a in analyses:
            for key in zip(a.patch_ids.tolist(), a.radii.tolist(), strict=True):
                union.setdefault(key, len(union))
        rw = random_watermarks(raw_key(seed), n, len(union), p.n_high).materialize(0, n)
        best_d = np.full(n, -np.inf)
        best_lp = np.zeros(n)
        for a in analyses:
            rows = [union[k] for k in zip(a.patch_ids.tolist(), a.radii.tolist(), strict=True)]
            w = np.asarray(rw)[:, rows]
            h = detector_coefficients(a.coeffs, p)
            d, _ = batch_detection_ratio(
                h, w, strengths(p), p.t_min, p.n_low, p.n_high, weight_cap=weight_cap(p)
            )
            d = np.nan_to_num(np.asarray(d), nan=-np.inf)
            lp = np.asarray(jax.vmap(lambda s, c=a.coeffs: ratios(c, s, p).log10_pfa_low)(w))
            take = d > best_d
            best_d = np.where(take, d, best_d)
            best_lp = np.where(take, lp, best_lp)
        lm = np.log10(len(analyses))
        return best_d, np.minimum(0.0, best_lp + lm), extra


# ---------------------------------------------------------------------------
# The baselines
# ---------------------------------------------------------------------------

_BASELINE_FIELDS = ("d_low", "log10_pfa_low", "n_matching", "n_bits", "ber", "watermarked",
                    "threshold")  # fmt: skip


def _baseline_fields(det) -> dict:
    """Stored fields of a ChoDetection (``d_low`` = its correlation); None: failed."""
    if det is None:
        out = dict.fromkeys(_BASELINE_FIELDS, math.nan)
        out.update(watermarked=False, n_matching=0)
        return out
    return {"d_low": det.correlation, "log10_pfa_low": det.log10_pfa,
            "n_matching": det.n_matching, "n_bits": det.n_bits, "ber": det.ber,
            "watermarked": det.watermarked, "threshold": det.threshold}  # fmt: skip


def _failure(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {exc}"


@dataclass(frozen=True)
class ChoMethod:
    """A baseline of :mod:`jaxmark.baselines` (:class:`BaselineMethod`) behind
    :class:`Method`.

    One trial key (``attempt`` 0); the payload is the key's own (``n_bits`` fair
    coins). A mesh whose norm histogram cannot be built (all norms equal, no face
    left) gives a failed detection with its error, as a PatchError does for the
    scheme.
    """

    baseline: BaselineMethod
    max_key_attempts: ClassVar[int] = 1
    key_refused: ClassVar[tuple] = ()
    key_lists: ClassVar[tuple[str, ...]] = ("d_low", "log10_pfa_low", "ber")
    times_preparation: ClassVar[bool] = False

    @property
    def name(self) -> str:
        return self.baseline.name

    def embed_role(self, strength: float) -> str:
        return baseline_embed_role(strength)

    def key(self, secret):
        return cho_key(secret)

    def embed(self, mesh, secret, strength):
        method = self.baseline.with_strength(strength)
        key = cho_key(secret)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", ChoWarning)
            marked, trace = method.embed(mesh, key, return_trace=True)
        fields = {
            "n_bits": method.params.n_bits,
            "passes": trace.passes,
            "converged": trace.converged,
            "empty_bins": len(trace.empty_bins),
            "unreached_bins": len(trace.unreached_bins),
            "warnings": [str(w.message) for w in caught if issubclass(w.category, ChoWarning)],
        }
        return marked, fields

    def prepare(self, vertices, faces):
        return as_mesh(vertices, faces)

    def detect(self, prepared, key) -> Outcome:
        p = self.baseline.params  # extraction does not depend on alpha
        payload = default_payload(key, p.n_bits)
        try:
            ext = self.baseline.extract(prepared, key)
            det = detection_from_bits(ext.bits, payload, p.pfa)
        except ValueError as exc:
            return Outcome(_baseline_fields(None), _failure(exc))
        return Outcome(_baseline_fields(det), None, ext)

    def detect_many(self, prepared, raw_keys):
        try:
            rows = [_baseline_fields(d) for d in self.baseline.detect_many(prepared, raw_keys)]
        except ValueError:
            rows = [_baseline_fields(None) for _ in raw_keys]
        return rows, {}

    def detect_mesh(self, vertices, faces, key) -> Outcome:
        try:
            return Outcome(_baseline_fields(self.baseline.detect(as_mesh(vertices, faces), key)))
        except ValueError as exc:
            return Outcome(_baseline_fields(None), _failure(exc))

    def score(self, outcome, n, seed):
        ext, n_bits = outcome.evidence, self.baseline.params.n_bits
        if ext is None or n == 0:
            return np.zeros(0), np.zeros(0), {}
        rng = np.random.default_rng(seed)
        payloads = rng.integers(0, 2, (n, n_bits), dtype=np.uint8)
        m, log10_pfa = log10_pfa_batch(ext.bits, payloads)
        return (2.0 * m - n_bits) / n_bits, log10_pfa, {}


def method_for(job) -> Method:
    """The :class:`Method` of a job (its ``method``, ``settings`` and ``baseline``)."""
    if job.method == DEFAULT_METHOD:
        return SpheroidalMethod(job.settings.params)
    return ChoMethod(job.baseline if job.baseline is not None else get_method(job.method))
