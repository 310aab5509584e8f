"""The trials of the evaluation: one embedding, or one attack on one marked mesh.

Two kinds of job, each a pure function of small arguments, run in a worker
process (or inline) and returning records for :mod:`jaxmark.evaluate.store`:

* :func:`run_embed_job` (mesh, trial, strength c): embed the trial's key into
  the original mesh with ``params.replace(strength=c)``, and measure the MRMS
  of the embedding (Metro, :func:`jaxmark.metrics.mrms`). One record, role
  ``"embed c=<c>"``, attack :data:`EMBEDDING`. The marked vertices come back
  beside the record so that every attack job of the trial reuses them.
* :func:`run_attack_job` (mesh, attack, trial), on the marked mesh of the trial
  at the main strength. The attack runs with the trial's attack seed on the
  marked mesh, and with the SAME seed on the unmarked mesh. Up to four
  records:

  ``h1``          detection of the attacked marked mesh with the right key;
  ``h0_unmarked`` detection of the attacked unmarked mesh with the right key;
  ``h0_keys``     M full wrong keys on the attacked marked mesh, each with its
                  own patch layout and watermark (``Analyzer.prepare`` once,
                  ``analyze`` per key: detection exactly as ``detect`` does it);
  ``h0_batch``    the paper's protocol (Sec. V: "1000 groups of K patches ...
                  a minimum of 1000 different watermark keys per group"): B
                  random watermark sequences (:func:`random_watermarks`)
                  against the right key's patches on the attacked marked mesh,
                  in one vectorized call (:func:`batch_detection_ratio`).

  Every detection record carries the analytic log10 Pfa of its D_L (the
  Gaussian model of App. C with the detection's own sigma, as the detector
  states it); for the batch, each sequence's own statistics from the
  detector's code (:func:`batch_log10_pfa`). A detection that cannot place a single patch
  (:class:`jaxmark.PatchError`) is recorded as D = NaN with its error.

Everything random is derived from the run seed and the record's key (mesh,
attack, trial) by SHA-256 (:func:`derive_seed`), never from process state, so
a job gives bit-identical records wherever and whenever it runs.

Methods. Every job carries the watermarking method it measures
(:data:`METHODS`): ``"spheroidal"`` (jaxmark's own scheme, the default, whose
records keep the keys they always had) or a multi-bit baseline of
:mod:`jaxmark.baselines` (``"cho-mean"``, ``"cho-variance"``: Cho, Prost and
Jung 2007, Methods I and II), run by :func:`run_baseline_embed_job` and
:func:`run_baseline_attack_job` through the same protocol: embed with the
trial's key, attack with the trial's attack seed (the same seed as the
spheroidal trial, so both methods meet the same attacked conditions), detect
with the trial's key; H0 = the wrong keys on the attacked marked mesh, the
right key on the attacked unmarked mesh, and the batch of B random payloads
against the right key's extraction (:func:`jaxmark.baselines.log10_pfa_batch`).
A baseline's detection statistic, stored as ``d_low`` so that the summary
treats every method alike, is the correlation of the extracted and embedded
bits (``2 matches / n - 1``, in [-1, 1]) and its ``log10_pfa_low`` the
binomial tail; its records also carry the bit error rate ``ber``. The
baseline's embedding record has the role ``"embed alpha=<alpha>"``
(:func:`baseline_embed_role`).

Trial keys are secrets ``"jaxmark-evaluate/<seed>/<mesh>/<trial>/<attempt>"``;
``attempt`` counts up from 0 past keys whose patches cannot all be placed on
the original mesh (embedding refuses them with a PatchError), at most
:data:`MAX_KEY_ATTEMPTS`. Wrong keys are raw threefry keys (no key
derivation) from :func:`derive_seed`; a baseline derives its own key
material from the same secrets (:func:`jaxmark.baselines.cho_key`, a stream
independent of the scheme's).
"""

from __future__ import annotations

import hashlib
import math
import time
from dataclasses import dataclass

import numpy as np

from jaxmark.attacks import TABLE3_ATTACKS as _TABLE3_PRESETS
from jaxmark.attacks import preset, resolve_presets
from jaxmark.evaluate.store import DEFAULT_METHOD
from jaxmark.scheme.params import Params

__all__ = [
    "DEFAULT_METHOD",
    "EMBEDDING",
    "METHODS",
    "TABLE3_ATTACKS",
    "H0_ROLES",
    "MAX_KEY_ATTEMPTS",
    "ROLES",
    "AttackJob",
    "EmbedJob",
    "Settings",
    "attack_preset",
    "baseline_embed_role",
    "batch_log10_pfa",
    "check_methods",
    "derive_seed",
    "embed_role",
    "raw_key",
    "resolve_attacks",
    "run_attack_job",
    "run_baseline_attack_job",
    "run_baseline_embed_job",
    "run_embed_job",
    "run_job",
    "trial_secret",
    "wrong_key",
]

EMBEDDING = "(embedding)"
ROLES = ("h1", "h0_unmarked", "h0_keys", "h0_batch")
H0_ROLES = ("h0_unmarked", "h0_keys", "h0_batch")
MAX_KEY_ATTEMPTS = 8

#: The methods ``jaxmark evaluate --method`` knows: the scheme and the baselines.
METHODS = (DEFAULT_METHOD, "cho-mean", "cho-variance")


def check_methods(methods) -> tuple[str, ...]:
    """``methods`` as a tuple without repeats; ValueError for an unknown or empty list."""
    out = tuple(dict.fromkeys(str(m).strip() for m in methods if str(m).strip()))
    if not out:
        raise ValueError("no method given")
    bad = [m for m in out if m not in METHODS]
    if bad:
        raise ValueError(f"unknown method {bad[0]!r}; choose from {', '.join(METHODS)}")
    return out


# ---------------------------------------------------------------------------
# Settings, seeds and keys
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class Settings:
    """What every job of a run shares.

    Attributes:
        params: the scheme's parameters; ``params.strength`` is the strength of
            the marked meshes that the attack jobs use.
        wrong_keys: M, full wrong keys per attack trial.
        h0_sequences: B, random watermark sequences per attack trial.
        mrms_samples: surface samples per side of the MRMS.
        seed: the run seed; all randomness is derived from it.
    """

    params: Params
    wrong_keys: int = 20
    h0_sequences: int = 1000
    mrms_samples: int = 100_000
    seed: int = 0

    def fingerprint(self) -> dict:
        """The settings as a JSON-ready dict: records of two runs are comparable iff equal."""
        return {
            "params": self.params.to_dict(),
            "wrong_keys": self.wrong_keys,
            "h0_sequences": self.h0_sequences,
            "mrms_samples": self.mrms_samples,
            "seed": self.seed,
        }


def derive_seed(*parts) -> int:
    """A 63-bit integer from SHA-256 of the parts joined by ``/`` (stable everywhere)."""
    h = hashlib.sha256("/".join(str(p) for p in parts).encode("utf-8")).digest()
    return int.from_bytes(h[:8], "big") >> 1


def trial_secret(seed: int, mesh: str, trial: int, attempt: int = 0) -> str:
    """The key of trial ``trial`` on ``mesh`` (its ``attempt``-th candidate)."""
    return f"jaxmark-evaluate/{seed}/{mesh}/{trial}/{attempt}"


def raw_key(value: int) -> np.ndarray:
    """A raw threefry key, uint32 (2,), from a 64-bit integer (high word first)."""
    return np.array([(value >> 32) & 0xFFFFFFFF, value & 0xFFFFFFFF], dtype=np.uint32)


def wrong_key(seed: int, mesh: str, attack: str, trial: int, j: int):
    """The j-th wrong key of an attack trial, as KeyStreams (a raw threefry key)."""
    from jaxmark.scheme.keys import key_streams

    return key_streams(raw_key(derive_seed(seed, mesh, attack, trial, "wrong", j)))


def embed_role(strength: float) -> str:
    """The role of the embedding record at strength c: ``"embed c=0.01"``."""
    return f"embed c={strength:g}"


def baseline_embed_role(alpha: float) -> str:
    """The role of a baseline's embedding record at strength alpha: ``"embed alpha=0.05"``."""
    return f"embed alpha={alpha:g}"


# ---------------------------------------------------------------------------
# Attacks
# ---------------------------------------------------------------------------


#: The names of the paper's Table III attacks (:data:`jaxmark.attacks.TABLE3_ATTACKS`):
#: simplification removing 30, 50, 70 % of the vertices and uniform noise of 0.1, 0.2,
#: 0.3 %, with no similarity after them.
TABLE3_ATTACKS = tuple(_TABLE3_PRESETS)

#: Attack names from a spec (``"paper"``, ``"liris"``, ``"table3"``, letters A-K,
#: preset names): :func:`jaxmark.attacks.resolve_presets`.
resolve_attacks = resolve_presets

#: ``(fn, params)`` of a preset attack name: :func:`jaxmark.attacks.preset`.
attack_preset = preset


# ---------------------------------------------------------------------------
# Jobs
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class EmbedJob:
    """Embed trial ``trial``'s key into ``mesh`` at strength ``strength``.

    ``keep``: return the marked vertices (the main strength's embedding, which
    the attack jobs use). ``method``: :data:`METHODS`; for a baseline,
    ``baseline`` is its :class:`jaxmark.baselines.BaselineMethod` and
    ``strength`` its alpha.
    """

    mesh: str
    trial: int
    strength: float
    settings: Settings
    keep: bool = False
    method: str = DEFAULT_METHOD
    baseline: object = None

    @property
    def label(self) -> str:
        if self.method != DEFAULT_METHOD:
            return f"{self.method} {self.mesh} trial {self.trial} embed alpha={self.strength:g}"
        return f"{self.mesh} trial {self.trial} embed c={self.strength:g}"


@dataclass(frozen=True)
class AttackJob:
    """One attack trial; ``roles`` are the records still missing."""

    mesh: str
    attack: str
    trial: int
    key_attempt: int
    settings: Settings
    roles: tuple[str, ...] = ROLES
    method: str = DEFAULT_METHOD
    baseline: object = None

    @property
    def label(self) -> str:
        head = "" if self.method == DEFAULT_METHOD else f"{self.method} "
        return f"{head}{self.mesh} trial {self.trial} {self.attack}"


def _mesh(vertices, faces):
    from jaxmark.mesh.io import Mesh

    return Mesh(vertices=np.asarray(vertices), faces=np.asarray(faces))


def _embedding_distortion(mesh, marked, job):
    """(marked vertices, Metro MRMS, its seconds, vertex RMS relative to the bounding-box
    diagonal) of an embedding, the MRMS sampled with the trial's own seed."""
    from jaxmark.metrics import mrms

    s = job.settings
    t0 = time.perf_counter()
    mv = np.asarray(marked.vertices)
    m = mrms(
        mesh.vertices,
        mesh.faces,
        mv,
        mesh.faces,
        n_samples=s.mrms_samples,
        seed=derive_seed(s.seed, job.mesh, job.trial, "mrms"),
    )
    mrms_s = time.perf_counter() - t0
    ref = np.asarray(mesh.vertices)
    diag = float(np.linalg.norm(ref.max(0) - ref.min(0)))
    return mv, m, mrms_s, float(np.sqrt(((mv - ref) ** 2).sum(1).mean()) / diag)


def run_embed_job(job: EmbedJob, vertices: np.ndarray, faces: np.ndarray):
    """Run an :class:`EmbedJob` on the original mesh ``vertices (n, 3)``, ``faces (m, 3)``.

    Returns ``(record, marked)`` with ``marked`` the marked vertices (n, 3) if
    ``job.keep``, else None. Raises PatchError when no key of
    :data:`MAX_KEY_ATTEMPTS` can be embedded.
    """
    from jaxmark import PatchError, embed

    s = job.settings
    params = s.params.replace(strength=job.strength)
    mesh = _mesh(vertices, faces)
    t0 = time.perf_counter()
    for attempt in range(MAX_KEY_ATTEMPTS):
        try:
            marked, trace = embed(
                mesh, trial_secret(s.seed, job.mesh, job.trial, attempt), params, return_trace=True
            )
            break
        except PatchError:
            continue
    else:
        raise PatchError(f"{job.label}: none of {MAX_KEY_ATTEMPTS} keys could be embedded")
    embed_s = time.perf_counter() - t0
    mv, m, mrms_s, vrms = _embedding_distortion(mesh, marked, job)
    record = {
        "mesh": job.mesh,
        "attack": EMBEDDING,
        "trial": job.trial,
        "method": DEFAULT_METHOD,
        "role": embed_role(job.strength),
        "strength": job.strength,
        "key_attempt": attempt,
        "iterations": len(trace.d_low) - 1,
        "d_low": trace.d_low[-1],
        "d_high": trace.d_high[-1],
        "mrms": m,
        "vertex_rms_rel": vrms,
        "embed_s": embed_s,
        "mrms_s": mrms_s,
    }
    return record, (mv if job.keep else None)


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
    import jax

    from jaxmark.scheme.embedder import ratios

    coeffs = np.asarray(coeffs, dtype=np.float64)
    # vmap, not jit: the inner detection_ratio is jitted and cached by shape, and the
    # detector's H0 mean (a Python float from params) stays concrete.
    fn = jax.vmap(lambda w: ratios(coeffs, w, params).log10_pfa_low)
    out = np.empty(len(rw))
    for start in range(0, len(rw), block):
        stop = min(start + block, len(rw))
        out[start:stop] = np.asarray(fn(rw.materialize(start, stop)))
    return out


def run_attack_job(job: AttackJob, vertices, faces, marked) -> list[dict]:
    """Run an :class:`AttackJob`.

    Args:
        vertices, faces: the original mesh, (n, 3) float and (m, 3) int.
        marked: (n, 3) the trial's marked vertices (same faces).

    Returns the records of ``job.roles`` (see the module docstring).
    """
    from jaxmark import PatchError
    from jaxmark.scheme.analysis import Analyzer
    from jaxmark.scheme.embedder import strengths
    from jaxmark.scheme.keys import key_streams
    from jaxmark.scheme.statistics import batch_detection_ratio, random_watermarks
    from jaxmark.scheme.watermark import detect, detection_from_coeffs

    s = job.settings
    p = s.params
    fn, kw = attack_preset(job.attack)
    aseed = derive_seed(s.seed, job.mesh, job.attack, job.trial, "attack")
    faces = np.asarray(faces)
    base = {"mesh": job.mesh, "attack": job.attack, "trial": job.trial, "method": DEFAULT_METHOD}
    records = []

    t0 = time.perf_counter()
    va, fa = fn(np.asarray(marked), faces, **kw, seed=aseed)
    attack_s = time.perf_counter() - t0
    right = key_streams(trial_secret(s.seed, job.mesh, job.trial, job.key_attempt))

    needs_marked = any(r in job.roles for r in ("h1", "h0_keys", "h0_batch"))
    if needs_marked:
        t0 = time.perf_counter()
        an = Analyzer(len(va), np.asarray(fa), p)
        x = np.array(np.asarray(va)[an.vertices])
        pr = an.prepare(x)
        prepare_s = time.perf_counter() - t0
        t0 = time.perf_counter()
        try:
            a_right = an.analyze(x, right, require_all=False, prepared=pr, with_maps=False)
            det, err = detection_from_coeffs(a_right.coeffs, a_right.patch_ids, right, p), None
        except PatchError as exc:
            a_right, det, err = None, None, f"PatchError: {exc}"
        detect_s = time.perf_counter() - t0

    if "h1" in job.roles:
        records.append({**base, "role": "h1", **_detection_fields(det), "error": err,
                        "n_vertices": len(va), "n_faces": len(fa), "attack_s": attack_s,
                        "prepare_s": prepare_s, "detect_s": detect_s})  # fmt: skip

    if "h0_batch" in job.roles:
        t0 = time.perf_counter()
        if a_right is None or s.h0_sequences == 0:
            d_b, l_b = np.zeros(0), np.zeros(0)
        else:
            bkey = raw_key(derive_seed(s.seed, job.mesh, job.attack, job.trial, "batch"))
            rw = random_watermarks(bkey, s.h0_sequences, a_right.coeffs.shape[0], p.n_high)
            d_b, _ = batch_detection_ratio(
                a_right.coeffs, rw, strengths(p), p.t_min, p.n_low, p.n_high
            )
            d_b = np.asarray(d_b)
            l_b = batch_log10_pfa(a_right.coeffs, rw, p)
        records.append({**base, "role": "h0_batch", "d_low": d_b, "log10_pfa_low": l_b,
                        "n_sequences": s.h0_sequences, "error": err,
                        "n_patches": 0 if a_right is None else len(a_right.patch_ids),
                        "seconds": time.perf_counter() - t0})  # fmt: skip

    if "h0_keys" in job.roles:
        t0 = time.perf_counter()
        rows, errors = [], 0
        for j in range(s.wrong_keys):
            st = wrong_key(s.seed, job.mesh, job.attack, job.trial, j)
            try:
                a = an.analyze(x, st, require_all=False, prepared=pr, with_maps=False)
                rows.append(_detection_fields(detection_from_coeffs(a.coeffs, a.patch_ids, st, p)))
            except PatchError:
                rows.append(_detection_fields(None))
                errors += 1
        dt = time.perf_counter() - t0
        lists = {k: [r[k] for r in rows] for k in ("d_low", "d_high", "log10_pfa_low", "n_patches")}
        records.append({**base, "role": "h0_keys", **lists,
                        "false_detections": sum(bool(r["watermarked"]) for r in rows),
                        "n_patch_errors": errors, "seconds": dt,
                        "seconds_per_key": dt / max(s.wrong_keys, 1)})  # fmt: skip

    if "h0_unmarked" in job.roles:
        t0 = time.perf_counter()
        vu, fu = fn(np.asarray(vertices), faces, **kw, seed=aseed)
        try:
            det_u, err_u = detect(_mesh(vu, fu), right, p), None
        except PatchError as exc:
            det_u, err_u = None, f"PatchError: {exc}"
        records.append({**base, "role": "h0_unmarked", **_detection_fields(det_u),
                        "error": err_u, "seconds": time.perf_counter() - t0})  # fmt: skip
    return records


# ---------------------------------------------------------------------------
# Baselines (multi-bit methods of jaxmark.baselines)
# ---------------------------------------------------------------------------


def _baseline(job):
    if job.baseline is None:
        from jaxmark.baselines import get_method

        return get_method(job.method)
    return job.baseline


def run_baseline_embed_job(job: EmbedJob, vertices: np.ndarray, faces: np.ndarray):
    """:func:`run_embed_job` for a baseline method: embed the trial's key (its default
    payload, ``n_bits`` fair coins) at alpha ``job.strength``, measure the MRMS."""
    import warnings

    from jaxmark.baselines import ChoWarning, cho_key

    s = job.settings
    method = _baseline(job).with_strength(job.strength)
    mesh = _mesh(vertices, faces)
    t0 = time.perf_counter()
    key = cho_key(trial_secret(s.seed, job.mesh, job.trial, 0))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ChoWarning)
        marked, trace = method.embed(mesh, key, return_trace=True)
    embed_s = time.perf_counter() - t0
    mv, m, mrms_s, vrms = _embedding_distortion(mesh, marked, job)
    record = {
        "mesh": job.mesh,
        "attack": EMBEDDING,
        "trial": job.trial,
        "method": job.method,
        "role": baseline_embed_role(job.strength),
        "strength": job.strength,
        "key_attempt": 0,
        "n_bits": method.params.n_bits,
        "passes": trace.passes,
        "converged": trace.converged,
        "empty_bins": len(trace.empty_bins),
        "unreached_bins": len(trace.unreached_bins),
        "warnings": [str(w.message) for w in caught if issubclass(w.category, ChoWarning)],
        "mrms": m,
        "vertex_rms_rel": vrms,
        "embed_s": embed_s,
        "mrms_s": mrms_s,
    }
    return record, (mv if job.keep else None)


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


def run_baseline_attack_job(job: AttackJob, vertices, faces, marked) -> list[dict]:
    """:func:`run_attack_job` for a baseline method (see the module docstring).

    A mesh whose norm histogram cannot be built (all norms equal, no face left)
    gives a failed detection (``d_low`` NaN) with its error, as a PatchError does
    for the scheme.
    """
    from jaxmark.baselines import cho_key, detection_from_bits, log10_pfa_batch

    s = job.settings
    method = _baseline(job)  # extraction does not depend on alpha
    p = method.params
    fn, kw = attack_preset(job.attack)
    aseed = derive_seed(s.seed, job.mesh, job.attack, job.trial, "attack")
    faces = np.asarray(faces)
    base = {"mesh": job.mesh, "attack": job.attack, "trial": job.trial, "method": job.method}
    records = []

    t0 = time.perf_counter()
    va, fa = fn(np.asarray(marked), faces, **kw, seed=aseed)
    attack_s = time.perf_counter() - t0
    attacked = _mesh(va, fa)
    right = cho_key(trial_secret(s.seed, job.mesh, job.trial, job.key_attempt))
    payload = right._streams(p.n_bits)[0]

    t0 = time.perf_counter()
    try:
        ext, err = method.extract(attacked, right), None
        det = detection_from_bits(ext.bits, payload, p.pfa)
    except ValueError as exc:
        ext, det, err = None, None, f"{type(exc).__name__}: {exc}"
    detect_s = time.perf_counter() - t0

    if "h1" in job.roles:
        records.append({**base, "role": "h1", **_baseline_fields(det), "error": err,
                        "n_vertices": len(va), "n_faces": len(fa), "attack_s": attack_s,
                        "detect_s": detect_s})  # fmt: skip

    if "h0_batch" in job.roles:
        t0 = time.perf_counter()
        if ext is None or s.h0_sequences == 0:
            d_b, l_b = np.zeros(0), np.zeros(0)
        else:
            rng = np.random.default_rng(derive_seed(s.seed, job.mesh, job.attack, job.trial,
                                                    job.method, "batch"))  # fmt: skip
            payloads = rng.integers(0, 2, (s.h0_sequences, p.n_bits), dtype=np.uint8)
            m_b, l_b = log10_pfa_batch(ext.bits, payloads)
            d_b = (2.0 * m_b - p.n_bits) / p.n_bits
        records.append({**base, "role": "h0_batch", "d_low": d_b, "log10_pfa_low": l_b,
                        "n_sequences": s.h0_sequences, "error": err,
                        "seconds": time.perf_counter() - t0})  # fmt: skip

    if "h0_keys" in job.roles:
        t0 = time.perf_counter()
        keys = [raw_key(derive_seed(s.seed, job.mesh, job.attack, job.trial, "wrong", j))
                for j in range(s.wrong_keys)]  # fmt: skip
        try:
            rows = [_baseline_fields(d) for d in method.detect_many(attacked, keys)]
        except ValueError:
            rows = [_baseline_fields(None) for _ in keys]
        dt = time.perf_counter() - t0
        lists = {k: [r[k] for r in rows] for k in ("d_low", "log10_pfa_low", "ber")}
        records.append({**base, "role": "h0_keys", **lists,
                        "false_detections": sum(bool(r["watermarked"]) for r in rows),
                        "seconds": dt,
                        "seconds_per_key": dt / max(s.wrong_keys, 1)})  # fmt: skip

    if "h0_unmarked" in job.roles:
        t0 = time.perf_counter()
        vu, fu = fn(np.asarray(vertices), faces, **kw, seed=aseed)
        try:
            det_u, err_u = method.detect(_mesh(vu, fu), right), None
        except ValueError as exc:
            det_u, err_u = None, f"{type(exc).__name__}: {exc}"
        records.append({**base, "role": "h0_unmarked", **_baseline_fields(det_u),
                        "error": err_u, "seconds": time.perf_counter() - t0})  # fmt: skip
    return records


def run_job(job, vertices, faces, marked=None):
    """Worker entry point: dispatch on the job's type and method; returns
    ``(records, marked_or_None)``."""
    baseline = getattr(job, "method", DEFAULT_METHOD) != DEFAULT_METHOD
    if isinstance(job, EmbedJob):
        fn = run_baseline_embed_job if baseline else run_embed_job
        rec, mv = fn(job, vertices, faces)
        return [rec], mv
    if isinstance(job, AttackJob):
        fn = run_baseline_attack_job if baseline else run_attack_job
        return fn(job, vertices, faces, marked), None
    raise TypeError(f"not a job: {type(job).__name__}")
