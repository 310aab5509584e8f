"""The trials of the evaluation: one embedding, or one attack on one marked mesh.

Two kinds of job, each a pure function of small arguments, run in a worker
process (or inline) and returning records for :mod:`jaxmark.evaluate.store`.
Every job carries the watermarking method it measures (:data:`METHODS`):
``"spheroidal"`` (jaxmark's own scheme, the default, whose records keep the keys
they always had) or a multi-bit baseline of :mod:`jaxmark.baselines`
(``"cho-mean"``, ``"cho-variance"``: Cho, Prost and Jung 2007, Methods I and II).
The same two job functions run every method, through its
:class:`~jaxmark.evaluate.methods.Method` adapter (:mod:`jaxmark.evaluate.methods`
says what differs between them):

* :func:`run_embed_job` (mesh, trial, strength): embed the trial's key into the
  original mesh at that strength (c for the scheme, alpha for a baseline), and
  measure the MRMS of the embedding (Metro, :func:`jaxmark.metrics.mrms`). One
  record, role ``"embed c=<c>"`` (a baseline's ``"embed alpha=<alpha>"``),
  attack :data:`EMBEDDING`. The marked vertices come back beside the record so
  that every attack job of the trial reuses them.
* :func:`run_attack_job` (mesh, attack, trial), on the marked mesh of the trial
  at the main strength. The attack runs with the trial's attack seed on the
  marked mesh, and with the SAME seed on the unmarked mesh (the same seed for
  every method, so that all meet the same attacked conditions). Up to four
  records:

  ``h1``          detection of the attacked marked mesh with the right key;
  ``h0_unmarked`` detection of the attacked unmarked mesh with the right key;
  ``h0_keys``     M full wrong keys on the attacked marked mesh, detected as
                  the method detects (for the scheme: each key with its own
                  patch layout and watermark, ``Analyzer.prepare`` once and
                  ``analyze`` per key);
  ``h0_batch``    the paper's protocol (Sec. V: "1000 groups of K patches ...
                  a minimum of 1000 different watermark keys per group"): B
                  random watermark sequences (a baseline: payloads) against the
                  right key's detection on the attacked marked mesh, in one
                  vectorized call.

  Every detection record carries the analytic log10 Pfa of its statistic as
  the detector states it: for the scheme the saddlepoint tail of D_L with the
  detection's own weights, and for the batch each sequence's own statistics
  from the detector's code (:func:`batch_log10_pfa`); for a baseline the
  binomial tail. A detection that fails (the scheme's
  :class:`jaxmark.PatchError`: no patch placed; a baseline's ValueError) is
  recorded as D = NaN with its error.

Everything random is derived from the run seed and the record's key (mesh,
attack, trial) by SHA-256 (:mod:`jaxmark.evaluate.seeds`), never from process
state, so a job gives bit-identical records wherever and whenever it runs.
Trial keys are secrets ``"jaxmark-evaluate/<seed>/<mesh>/<trial>/<attempt>"``;
``attempt`` counts up from 0 past keys that the method refuses (the scheme: keys
whose patches cannot all be placed on the original mesh), at most
:data:`MAX_KEY_ATTEMPTS`. Wrong keys are raw threefry keys (no key derivation);
each method derives its own key material from the same secrets.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from jaxmark.attacks import TABLE3_ATTACKS as _TABLE3_PRESETS
from jaxmark.attacks import preset, resolve_presets
from jaxmark.evaluate.methods import (
    DEFAULT_METHOD,
    MAX_KEY_ATTEMPTS,
    METHODS,
    as_mesh,
    baseline_embed_role,
    batch_log10_pfa,
    check_methods,
    embed_role,
    method_for,
)
from jaxmark.evaluate.seeds import derive_seed, raw_key, trial_secret, wrong_key
from jaxmark.scheme.params import Params

__all__ = [
    "DEFAULT_METHOD",
    "EMBEDDING",
    "H0_ROLES",
    "MAX_KEY_ATTEMPTS",
    "METHODS",
    "ROLES",
    "TABLE3_ATTACKS",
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
    "run_embed_job",
    "run_job",
    "trial_secret",
    "wrong_key",
]

EMBEDDING = "(embedding)"
ROLES = ("h1", "h0_unmarked", "h0_keys", "h0_batch")
H0_ROLES = ("h0_unmarked", "h0_keys", "h0_batch")


# ---------------------------------------------------------------------------
# Settings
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
    ``job.keep``, else None. Raises PatchError when none of the method's trial keys
    (:data:`MAX_KEY_ATTEMPTS` for the scheme) can be embedded.
    """
    s = job.settings
    method = method_for(job)
    mesh = as_mesh(vertices, faces)
    t0 = time.perf_counter()
    for attempt in range(method.max_key_attempts):
        try:
            secret = trial_secret(s.seed, job.mesh, job.trial, attempt)
            marked, fields = method.embed(mesh, secret, job.strength)
            break
        except method.key_refused:
            continue
    else:
        from jaxmark import PatchError

        raise PatchError(f"{job.label}: none of {method.max_key_attempts} keys could be embedded")
    embed_s = time.perf_counter() - t0
    mv, m, mrms_s, vrms = _embedding_distortion(mesh, marked, job)
    record = {
        "mesh": job.mesh,
        "attack": EMBEDDING,
        "trial": job.trial,
        "method": method.name,
        "role": method.embed_role(job.strength),
        "strength": job.strength,
        "key_attempt": attempt,
        **fields,
        "mrms": m,
        "vertex_rms_rel": vrms,
        "embed_s": embed_s,
        "mrms_s": mrms_s,
    }
    return record, (mv if job.keep else None)


def run_attack_job(job: AttackJob, vertices, faces, marked) -> list[dict]:
    """Run an :class:`AttackJob`.

    Args:
        vertices, faces: the original mesh, (n, 3) float and (m, 3) int.
        marked: (n, 3) the trial's marked vertices (same faces).

    Returns the records of ``job.roles`` (see the module docstring).
    """
    s = job.settings
    method = method_for(job)
    fn, kw = attack_preset(job.attack)
    aseed = derive_seed(s.seed, job.mesh, job.attack, job.trial, "attack")
    faces = np.asarray(faces)
    base = {"mesh": job.mesh, "attack": job.attack, "trial": job.trial, "method": method.name}
    records = []

    t0 = time.perf_counter()
    va, fa = fn(np.asarray(marked), faces, **kw, seed=aseed)
    attack_s = time.perf_counter() - t0
    right = method.key(trial_secret(s.seed, job.mesh, job.trial, job.key_attempt))

    if any(r in job.roles for r in ("h1", "h0_keys", "h0_batch")):
        t0 = time.perf_counter()
        prepared = method.prepare(va, fa)
        prepare_s = time.perf_counter() - t0
        t0 = time.perf_counter()
        found = method.detect(prepared, right)
        detect_s = time.perf_counter() - t0

    if "h1" in job.roles:
        rec = {**base, "role": "h1", **found.fields, "error": found.error,
               "n_vertices": len(va), "n_faces": len(fa), "attack_s": attack_s}  # fmt: skip
        if method.times_preparation:
            rec["prepare_s"] = prepare_s
        records.append({**rec, "detect_s": detect_s})

    if "h0_batch" in job.roles:
        t0 = time.perf_counter()
        # A baseline's own draws carry its name; the scheme's keep the seeds they had.
        salt = () if method.name == DEFAULT_METHOD else (method.name,)
        bseed = derive_seed(s.seed, job.mesh, job.attack, job.trial, *salt, "batch")
        d_b, l_b, extra = method.score(found, s.h0_sequences, bseed)
        records.append({**base, "role": "h0_batch", "d_low": d_b, "log10_pfa_low": l_b,
                        "n_sequences": s.h0_sequences, "error": found.error, **extra,
                        "seconds": time.perf_counter() - t0})  # fmt: skip

    if "h0_keys" in job.roles:
        t0 = time.perf_counter()
        keys = [raw_key(derive_seed(s.seed, job.mesh, job.attack, job.trial, "wrong", j))
                for j in range(s.wrong_keys)]  # fmt: skip
        rows, extra = method.detect_many(prepared, keys)
        dt = time.perf_counter() - t0
        lists = {k: [r[k] for r in rows] for k in method.key_lists}
        records.append({**base, "role": "h0_keys", **lists,
                        "false_detections": sum(bool(r["watermarked"]) for r in rows),
                        **extra, "seconds": dt,
                        "seconds_per_key": dt / max(s.wrong_keys, 1)})  # fmt: skip

    if "h0_unmarked" in job.roles:
        t0 = time.perf_counter()
        vu, fu = fn(np.asarray(vertices), faces, **kw, seed=aseed)
        found_u = method.detect_mesh(vu, fu, right)
        records.append({**base, "role": "h0_unmarked", **found_u.fields,
                        "error": found_u.error, "seconds": time.perf_counter() - t0})  # fmt: skip
    return records


def run_job(job, vertices, faces, marked=None):
    """Worker entry point: dispatch on the job's type; returns
    ``(records, marked_or_None)``."""
    if isinstance(job, EmbedJob):
        rec, mv = run_embed_job(job, vertices, faces)
        return [rec], mv
    if isinstance(job, AttackJob):
        return run_attack_job(job, vertices, faces, marked), None
    raise TypeError(f"not a job: {type(job).__name__}")
