"""From stored records to the figures of a cell (one mesh, one attack): EER, ROC, Pfa.

Samples of D_L per cell, in trial order:

* ``h1``: one detection per trial (right key, attacked marked mesh);
* ``keys``: M full wrong keys per trial on the attacked marked mesh;
* ``unmarked``: the right key on the attacked unmarked mesh, one per trial;
* ``full``: ``keys`` and ``unmarked`` together, the H0 of the table's
  "full wrong keys" column;
* ``batch``: B random watermark sequences per trial against the right key's
  patches (the paper's protocol, Sec. V).

For each H0 sample against ``h1``:

* the Gaussian-fit EER (:func:`jaxmark.scheme.roc.gaussian_eer`, in
  log10, so that 1e-35 or 1e-400 is a number and not 0), over the finite
  values (a detection that could place no patch, D = NaN, has no D to fit;
  the count of such failures is reported beside it);
* the empirical ROC and its EER, with a failed detection counted as
  D = -1 (below every real D in (0, 1]): a miss under H1, no alarm under H0;
* the analytic false-alarm probability against the measured rate: for each
  level alpha in :data:`PFA_LEVELS`, the share of H0 detections whose
  analytic Pfa (as the detector states it: for the scheme the saddlepoint tail
  of D_L with each detection's own weights; for a baseline the binomial tail)
  is <= alpha. Were the model exact, the share would be alpha.

Every method (:data:`jaxmark.evaluate.trials.METHODS`) has its own cells,
from its own records (``method`` field; absent = ``"spheroidal"``); for a
multi-bit baseline ``d_low`` is the bit correlation, and its cells also carry
the bit error rate of the H1 detections (mean, max over the trials).

Nothing here depends on timings, so two runs with the same records give the
same summary, whatever order the records were written in.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np

from jaxmark.evaluate.store import DEFAULT_METHOD, as_float, as_float_array, record_method
from jaxmark.evaluate.trials import EMBEDDING, baseline_embed_role, embed_role

__all__ = [
    "FAILED_D",
    "H0_SAMPLES",
    "PFA_LEVELS",
    "CellData",
    "ber_summary",
    "cell_summary",
    "collect_cells",
    "embedding_summary",
    "sample_summary",
    "summarize",
    "timing_summary",
]

PFA_LEVELS = (1e-1, 1e-2, 1e-3)
FAILED_D = -1.0
H0_SAMPLES = ("full", "keys", "unmarked", "batch")


@dataclass
class CellData:
    """The D_L samples of one (mesh, attack) cell; each array is (n,) float64, NaN = failed.

    ``*_log10_pfa`` are the analytic log10 Pfa of the same detections.
    ``trials`` lists the trials with a complete set of records.
    """

    mesh: str
    attack: str
    trials: list = field(default_factory=list)
    h1: np.ndarray = field(default_factory=lambda: np.zeros(0))
    h1_log10_pfa: np.ndarray = field(default_factory=lambda: np.zeros(0))
    h1_d_high: np.ndarray = field(default_factory=lambda: np.zeros(0))
    keys: np.ndarray = field(default_factory=lambda: np.zeros(0))
    keys_log10_pfa: np.ndarray = field(default_factory=lambda: np.zeros(0))
    unmarked: np.ndarray = field(default_factory=lambda: np.zeros(0))
    unmarked_log10_pfa: np.ndarray = field(default_factory=lambda: np.zeros(0))
    batch: np.ndarray = field(default_factory=lambda: np.zeros(0))
    batch_log10_pfa: np.ndarray = field(default_factory=lambda: np.zeros(0))
    h1_ber: np.ndarray = field(default_factory=lambda: np.zeros(0))
    method: str = DEFAULT_METHOD

    @property
    def full(self) -> np.ndarray:
        return np.concatenate([self.keys, self.unmarked])

    @property
    def full_log10_pfa(self) -> np.ndarray:
        return np.concatenate([self.keys_log10_pfa, self.unmarked_log10_pfa])

    def sample(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """``(d, log10_pfa)`` of an H0 sample name in :data:`H0_SAMPLES`."""
        return getattr(self, name), getattr(self, f"{name}_log10_pfa")


def collect_cells(
    records: Iterable[dict],
    meshes: Sequence[str],
    attacks: Sequence[str],
    trials: int,
    method: str = DEFAULT_METHOD,
) -> dict[tuple[str, str], CellData]:
    """Gather the samples of every (mesh, attack) over trials 0..trials-1, from the
    records of ``method`` only.

    A trial enters a cell only when all four of its records (h1, h0_unmarked,
    h0_keys, h0_batch) are stored, so that a partial trial never biases one
    sample against another.
    """
    index = {}
    for r in records:
        if record_method(r) == method:
            index[(r["mesh"], r["attack"], int(r["trial"]), r["role"])] = r
    cells = {}
    for mesh in meshes:
        for attack in attacks:
            c = CellData(mesh, attack, method=method)
            parts: dict[str, list] = {k: [] for k in (
                "h1", "h1_log10_pfa", "h1_d_high", "keys", "keys_log10_pfa", "unmarked",
                "unmarked_log10_pfa", "batch", "batch_log10_pfa", "h1_ber")}  # fmt: skip
            for t in range(trials):
                recs = [index.get((mesh, attack, t, role)) for role in
                        ("h1", "h0_unmarked", "h0_keys", "h0_batch")]  # fmt: skip
                if any(r is None for r in recs):
                    continue
                h1, un, keys, batch = recs
                c.trials.append(t)
                parts["h1"].append([as_float(h1["d_low"])])
                parts["h1_log10_pfa"].append([as_float(h1["log10_pfa_low"])])
                parts["h1_d_high"].append([as_float(h1.get("d_high"))])
                parts["h1_ber"].append([as_float(h1.get("ber"))])
                parts["unmarked"].append([as_float(un["d_low"])])
                parts["unmarked_log10_pfa"].append([as_float(un["log10_pfa_low"])])
                parts["keys"].append(as_float_array(keys["d_low"]))
                parts["keys_log10_pfa"].append(as_float_array(keys["log10_pfa_low"]))
                parts["batch"].append(as_float_array(batch["d_low"]))
                parts["batch_log10_pfa"].append(as_float_array(batch["log10_pfa_low"]))
            for k, v in parts.items():
                setattr(
                    c, k, np.concatenate([np.asarray(x, float) for x in v]) if v else np.zeros(0)
                )
            cells[(mesh, attack)] = c
    return cells


def _finite(x: np.ndarray) -> np.ndarray:
    return x[np.isfinite(x)]


def _moments(x: np.ndarray) -> dict:
    f = _finite(x)
    return {
        "n": int(x.size),
        "n_failed": int(x.size - f.size),
        "mean": float(f.mean()) if f.size else None,
        "std": float(f.std(ddof=1)) if f.size > 1 else None,
    }


def sample_summary(h0: np.ndarray, h0_log10_pfa: np.ndarray, h1: np.ndarray) -> dict:
    """The figures of one H0 sample against H1 (see the module docstring).

    Args: h0 (n0,) D_L under H0, h0_log10_pfa (n0,) their analytic log10 Pfa,
    h1 (n1,) D_L under H1; NaN marks a failed detection.

    Returns a JSON-ready dict: ``n``, ``n_failed``, ``mean``, ``std`` of H0;
    ``log10_eer`` (Gaussian fit; None when either side has fewer than 2 finite
    values), ``eer_threshold``; ``empirical_eer`` and its count basis; and
    ``pfa_calibration``: per level alpha, the measured share of H0 with analytic
    Pfa <= alpha and the count.
    """
    from jaxmark.scheme.roc import empirical_roc, gaussian_eer

    out = _moments(h0)
    f0, f1 = _finite(h0), _finite(h1)
    if f0.size >= 2 and f1.size >= 2:
        out["log10_eer"] = float(gaussian_eer(f0, f1).log10_eer)
        m0, s0, m1, s1 = f0.mean(), f0.std(ddof=1), f1.mean(), f1.std(ddof=1)
        out["eer_threshold"] = float((m0 * s1 + m1 * s0) / (s0 + s1)) if s0 + s1 > 0 else None
    else:
        out["log10_eer"] = None
        out["eer_threshold"] = None
    if h0.size and h1.size:
        roc = empirical_roc(
            np.where(np.isfinite(h0), h0, FAILED_D), np.where(np.isfinite(h1), h1, FAILED_D)
        )
        # empirical EER: min over T of max(Pfa(T), Pfr(T)) (roc.empirical_eer)
        out["empirical_eer"] = float(np.min(np.maximum(np.asarray(roc.pfa), np.asarray(roc.pfr))))
    else:
        out["empirical_eer"] = None
    lp = np.asarray(h0_log10_pfa, float)
    cal = []
    for alpha in PFA_LEVELS:
        hits = int(np.sum(np.isfinite(lp) & (lp <= math.log10(alpha))))
        cal.append({"alpha": alpha, "count": hits,
                    "measured": hits / lp.size if lp.size else None})  # fmt: skip
    out["pfa_calibration"] = cal
    return out


def ber_summary(ber: np.ndarray) -> dict:
    """Bit error rate of the H1 detections of a cell: ``n``, ``n_failed`` (no
    extraction: NaN), ``mean``, ``max`` over the finite values."""
    f = _finite(np.asarray(ber, float))
    return {
        "n": int(np.size(ber)),
        "n_failed": int(np.size(ber) - f.size),
        "mean": float(f.mean()) if f.size else None,
        "max": float(f.max()) if f.size else None,
    }


def cell_summary(cell: CellData, ber: bool = False) -> dict:
    """All figures of a cell: H1 moments, and :func:`sample_summary` for each H0 sample;
    with ``ber`` (multi-bit methods) also :func:`ber_summary` of the H1 detections."""
    h1 = _moments(cell.h1)
    lp = _finite(cell.h1_log10_pfa)
    h1["median_log10_pfa"] = float(np.median(lp)) if lp.size else None
    out = {
        "mesh": cell.mesh,
        "attack": cell.attack,
        "trials": len(cell.trials),
        "h1": h1,
        "h0": {name: sample_summary(*cell.sample(name), cell.h1) for name in H0_SAMPLES},
    }
    if ber:
        out["ber"] = ber_summary(cell.h1_ber)
    return out


def embedding_summary(
    records: Iterable[dict],
    meshes: Sequence[str],
    strengths: Sequence[float],
    trials: int,
    method: str = DEFAULT_METHOD,
) -> list[dict]:
    """Per (mesh, c): the median, min and max MRMS over the embeddings of trials < ``trials``
    (of ``method``; a baseline's strengths are its alphas)."""
    role = embed_role if method == DEFAULT_METHOD else baseline_embed_role
    index = {(r["mesh"], r["role"], int(r["trial"])): r for r in records
             if r["attack"] == EMBEDDING and record_method(r) == method}  # fmt: skip
    out = []
    for mesh in meshes:
        for c in strengths:
            vals = [as_float(index[(mesh, role(c), t)]["mrms"])
                    for t in range(trials) if (mesh, role(c), t) in index]  # fmt: skip
            out.append({
                "mesh": mesh, "strength": c, "n": len(vals),
                "median_mrms": float(np.median(vals)) if vals else None,
                "min_mrms": float(min(vals)) if vals else None,
                "max_mrms": float(max(vals)) if vals else None,
            })  # fmt: skip
    return out


def summarize(
    records,
    meshes,
    attacks,
    trials,
    strengths,
    mrms_trials,
    methods=(DEFAULT_METHOD,),
    baseline_strengths=None,
) -> dict:
    """Cells and embeddings of a run (JSON-ready, no timings).

    The spheroidal scheme's cells and embeddings are ``cells`` and ``embeddings``
    (empty when it is not among ``methods``); when other methods are measured,
    ``methods`` maps each of them to its own ``cells`` (with the BER) and
    ``embeddings`` (at its alpha, ``baseline_strengths[method]``). A run of the
    scheme alone gives exactly the summary it always gave.
    """
    records = list(records)
    out = {"cells": [], "embeddings": []}
    if DEFAULT_METHOD in methods:
        cells = collect_cells(records, meshes, attacks, trials)
        out["cells"] = [cell_summary(cells[(m, a)]) for m in meshes for a in attacks]
        out["embeddings"] = embedding_summary(records, meshes, strengths, mrms_trials)
    others = [m for m in methods if m != DEFAULT_METHOD]
    if others:
        out["methods"] = {}
        for method in others:
            cells = collect_cells(records, meshes, attacks, trials, method)
            alphas = (baseline_strengths or {}).get(method, ())
            out["methods"][method] = {
                "cells": [cell_summary(cells[(m, a)], ber=True) for m in meshes for a in attacks],
                "embeddings": embedding_summary(records, meshes, alphas, trials, method),
            }
    return out


def _median(vals) -> float | None:
    vals = [float(v) for v in vals if v is not None and math.isfinite(float(v))]
    return float(np.median(vals)) if vals else None


def timing_summary(
    records: Iterable[dict], main_strength: float, method: str = DEFAULT_METHOD
) -> dict:
    """Per mesh, medians of the measured seconds of ``method``'s records: embedding (all
    strengths, and the main one), and per attack trial its parts (attack, prepare,
    right-key detection, one wrong key, the batch H0, the unmarked detection) and total."""
    main_role = (embed_role if method == DEFAULT_METHOD else baseline_embed_role)(main_strength)
    by_mesh: dict[str, dict[str, list]] = {}
    for r in records:
        if record_method(r) != method:
            continue
        d = by_mesh.setdefault(r["mesh"], {})
        if r["attack"] == EMBEDDING:
            d.setdefault("embed_s", []).append(r.get("embed_s"))
            d.setdefault("mrms_s", []).append(r.get("mrms_s"))
            if r["role"] == main_role:
                d.setdefault("embed_main_s", []).append(r.get("embed_s"))
            continue
        role = r["role"]
        if role == "h1":
            for k in ("attack_s", "prepare_s", "detect_s"):
                d.setdefault(k, []).append(r.get(k))
        elif role == "h0_keys":
            d.setdefault("wrong_key_s", []).append(r.get("seconds_per_key"))
            d.setdefault("wrong_keys_s", []).append(r.get("seconds"))
        elif role == "h0_batch":
            d.setdefault("batch_s", []).append(r.get("seconds"))
        elif role == "h0_unmarked":
            d.setdefault("unmarked_s", []).append(r.get("seconds"))
    out = {}
    for mesh, d in by_mesh.items():
        med = {k: _median(v) for k, v in d.items()}
        parts = [med.get(k) for k in ("attack_s", "prepare_s", "detect_s", "wrong_keys_s",
                                      "batch_s", "unmarked_s")]  # fmt: skip
        med["attack_trial_s"] = sum(p for p in parts if p is not None) if any(parts) else None
        med["n_embeddings"] = len(d.get("embed_s", []))
        med["n_attack_trials"] = len(d.get("attack_s", []))
        out[mesh] = med
    return out
