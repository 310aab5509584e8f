"""An evaluation's configuration, its result, and the user-facing error."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from jaxmark.evaluate import trials as T
from jaxmark.evaluate.store import DEFAULT_METHOD

__all__ = ["EvalConfig", "EvalError", "RunResult", "resolve_baselines"]


class EvalError(ValueError):
    """A user-facing problem with an evaluation (settings clash, bad mesh list)."""


@dataclass(frozen=True)
class EvalConfig:
    """An evaluation run.

    Attributes:
        meshes: mesh files; each is named by its file stem (``fandisk``).
        attacks: preset attack names (see :func:`trials.resolve_attacks`).
        trials: N, trials (keys) per mesh; each trial runs every attack.
        out: the output folder.
        settings: the shared :class:`trials.Settings`.
        strengths: the c_nm of Table II.
        mrms_trials: embeddings per strength for Table II (None: ``trials``).
        workers: local processes (1: inline; 0: one per CPU core).
        scheduler: a Dask scheduler address; overrides ``workers``.
        progress: show a progress bar on stderr.
        plots: write the PNG figures (skipped with a message without matplotlib).
        cache_dir: where marked meshes are cached (None: ``out/cache``).
        methods: the watermarking methods measured (:data:`trials.METHODS`:
            ``"spheroidal"``, ``"cho-mean"``, ``"cho-variance"``); default the
            scheme alone.
        baseline_params: per baseline method, ``ChoParams`` overrides
            (``{"cho-mean": {"alpha": 0.02, "n_bits": 64}}``); its ``alpha`` is
            the strength of its marked meshes.
    """

    meshes: tuple[str, ...]
    attacks: tuple[str, ...]
    trials: int
    out: Path
    settings: T.Settings
    strengths: tuple[float, ...] = (0.003, 0.006, 0.01)
    mrms_trials: int | None = None
    workers: int = 0
    scheduler: str | None = None
    progress: bool = True
    plots: bool = True
    cache_dir: Path | None = None
    methods: tuple[str, ...] = (DEFAULT_METHOD,)
    baseline_params: Mapping[str, Mapping] = field(default_factory=dict)


def resolve_baselines(config: EvalConfig) -> dict:
    """The :class:`jaxmark.baselines.BaselineMethod` of every baseline in ``config.methods``
    (with its ``baseline_params``); EvalError for an unknown method or bad parameters."""
    try:
        methods = T.check_methods(config.methods)
    except ValueError as exc:
        raise EvalError(str(exc)) from None
    unknown = [m for m in config.baseline_params if m not in T.METHODS or m == DEFAULT_METHOD]
    if unknown:
        raise EvalError(f"baseline_params for {unknown[0]!r}, which is not a baseline method")
    from jaxmark.baselines import get_method

    out = {}
    for m in methods:
        if m == DEFAULT_METHOD:
            continue
        try:
            out[m] = get_method(m, **dict(config.baseline_params.get(m, {})))
        except (TypeError, ValueError) as exc:
            raise EvalError(f"{m}: {exc}") from None
    return out


@dataclass
class RunResult:
    """What a run did: ``summary`` (as in summary.json), new records, failed jobs, files,
    wall seconds, and the backend that ran the jobs (``"inline"``, ``"processes (P)"``,
    ``"dask (...)"``, or ``None`` when nothing was left to do)."""

    summary: dict
    new_records: int
    failures: list = field(default_factory=list)
    files: list = field(default_factory=list)
    seconds: float = 0.0
    backend: str | None = None
