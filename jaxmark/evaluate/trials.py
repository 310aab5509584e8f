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

Trial keys are secrets ``"jaxmark-evaluate/<seed>/<mesh>/<trial>/<attempt>"``;
``attempt`` counts up from 0 past keys whose patches cannot all be placed on
the original mesh (embedding refuses them with a PatchError), at most
:data:`MAX_KEY_ATTEMPTS`. Wrong keys are raw threefry keys (no key
derivation) from :func:`derive_seed`.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import time
from dataclasses import dataclass

import numpy as np

from jaxmark.scheme.params import Params

__all__ = [
    "EMBEDDING",
    "H0_ROLES",
    "MAX_KEY_ATTEMPTS",
    "ROLES",
    "AttackJob",
    "EmbedJob",
    "Settings",
    "attack_preset",
    "batch_log10_pfa",
    "derive_seed",
    "embed_role",
    "params_from_dict",
    "params_to_dict",
    "raw_key",
    "resolve_attacks",
    "run_attack_job",
    "run_embed_job",
    "run_job",
    "trial_secret",
    "wrong_key",
]

EMBEDDING = "(embedding)"
ROLES = ("h1", "h0_unmarked", "h0_keys", "h0_batch")
H0_ROLES = ("h0_unmarked", "h0_keys", "h0_batch")
MAX_KEY_ATTEMPTS = 8


# ---------------------------------------------------------------------------
# Settings, seeds and keys
# ---------------------------------------------------------------------------


def params_to_dict(params: Params) -> dict:
    """``Params`` as a JSON-ready dict (the smoothing as a nested dict)."""
    return dataclasses.asdict(params)


def params_from_dict(d: dict) -> Params:
    """Inverse of :func:`params_to_dict`."""
    from jaxmark.mesh.smoothing import SmoothingParams

    d = dict(d)
    d["smoothing"] = SmoothingParams(**d["smoothing"])
    return Params(**d)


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
            "params": params_to_dict(self.params),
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


# ---------------------------------------------------------------------------
# Attacks
# ---------------------------------------------------------------------------


def _presets() -> dict:
    from jaxmark.attacks import LIRIS_ATTACKS, PAPER_ATTACKS

    return {**PAPER_ATTACKS, **LIRIS_ATTACKS}


def resolve_attacks(spec: str) -> tuple[str, ...]:
    """Attack names from ``"paper"``, ``"liris"`` or a comma list of preset names.

    A single letter A..K stands for the paper's attack of that row of Table I
    (``"A,B,E,H"``). Unknown names raise ValueError listing the known ones.
    """
    from jaxmark.attacks import LIRIS_ATTACKS, PAPER_ATTACKS

    presets = _presets()
    letters = {name.split("_", 1)[0]: name for name in PAPER_ATTACKS}
    out: list[str] = []
    for part in (p.strip() for p in spec.split(",")):
        if not part:
            continue
        if part == "paper":
            names = list(PAPER_ATTACKS)
        elif part == "liris":
            names = list(LIRIS_ATTACKS)
        elif part in presets:
            names = [part]
        elif part.upper() in letters and len(part) == 1:
            names = [letters[part.upper()]]
        else:
            raise ValueError(
                f"unknown attack {part!r}; give paper, liris, a letter A-K or one of: "
                + ", ".join(sorted(presets))
            )
        out.extend(n for n in names if n not in out)
    if not out:
        raise ValueError("no attack given")
    return tuple(out)


def attack_preset(name: str):
    """``(fn, params)`` of a preset attack name."""
    return _presets()[name]


# ---------------------------------------------------------------------------
# Jobs
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class EmbedJob:
    """Embed trial ``trial``'s key into ``mesh`` at strength ``strength``.

    ``keep``: return the marked vertices (the main strength's embedding, which
    the attack jobs use).
    """

    mesh: str
    trial: int
    strength: float
    settings: Settings
    keep: bool = False

    @property
    def label(self) -> str:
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

    @property
    def label(self) -> str:
        return f"{self.mesh} trial {self.trial} {self.attack}"


def _mesh(vertices, faces):
    from jaxmark.mesh.io import Mesh

    return Mesh(vertices=np.asarray(vertices), faces=np.asarray(faces))


def run_embed_job(job: EmbedJob, vertices: np.ndarray, faces: np.ndarray):
    """Run an :class:`EmbedJob` on the original mesh ``vertices (n, 3)``, ``faces (m, 3)``.

    Returns ``(record, marked)`` with ``marked`` the marked vertices (n, 3) if
    ``job.keep``, else None. Raises PatchError when no key of
    :data:`MAX_KEY_ATTEMPTS` can be embedded.
    """
    from jaxmark import PatchError, embed
    from jaxmark.metrics import mrms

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
    record = {
        "mesh": job.mesh,
        "attack": EMBEDDING,
        "trial": job.trial,
        "role": embed_role(job.strength),
        "strength": job.strength,
        "key_attempt": attempt,
        "iterations": len(trace.d_low) - 1,
        "d_low": trace.d_low[-1],
        "d_high": trace.d_high[-1],
        "mrms": m,
        "vertex_rms_rel": float(np.sqrt(((mv - ref) ** 2).sum(1).mean()) / diag),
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
    base = {"mesh": job.mesh, "attack": job.attack, "trial": job.trial}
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
            a_right = an.analyze(x, right, require_all=False, prepared=pr)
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
                a = an.analyze(x, st, require_all=False, prepared=pr)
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


def run_job(job, vertices, faces, marked=None):
    """Worker entry point: dispatch on the job's type; returns ``(records, marked_or_None)``."""
    if isinstance(job, EmbedJob):
        rec, mv = run_embed_job(job, vertices, faces)
        return [rec], mv
    if isinstance(job, AttackJob):
        return run_attack_job(job, vertices, faces, marked), None
    raise TypeError(f"not a job: {type(job).__name__}")
