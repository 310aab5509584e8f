"""Running an evaluation: plan what is missing, run it inline, on local processes or
on a Dask cluster, store each record as it comes, and write the tables at the end.

Files in the output folder ``DIR``:

* ``run.json``: the settings fingerprint (scheme parameters, wrong keys, batch
  size, MRMS samples, seed), the SHA-256 of every mesh file, a digest of
  the scheme's code and, once a baseline method has run, its parameters
  (``baselines``). A later run into the same folder must have the same
  settings, meshes and baseline parameters (it may add trials, attacks,
  meshes, strengths or methods); otherwise it stops with an error. A changed
  code digest is warned about.
* ``records.jsonl``: every record (:mod:`jaxmark.evaluate.store`), fsynced
  one by one. A re-run skips every job whose records are all there, so an
  interrupted run resumes where it stopped.
* ``cache/``: the marked mesh of each (method, mesh, trial) at the main
  strength (``.npz``), so that all attacks of a trial, in this run and in a
  resumed one, reuse one embedding.
* ``errors.jsonl``: jobs that raised (the run goes on with the others; their
  records are missing, so the next run retries them).
* ``summary.json``, ``tables.md`` (Tables I and II and the details, and for
  each baseline method its Table I, bit error rates and MRMS; nothing in them
  depends on timing, so an interrupted and resumed run writes the same files
  as an uninterrupted one), ``timings.md``, and ``plots/*.png`` (the
  spheroidal scheme's).

Methods (``EvalConfig.methods``, ``jaxmark evaluate --method``): the spheroidal
scheme (default) and the baselines of :mod:`jaxmark.baselines`, each with its
own embeddings and attack jobs through the same protocol (see
:mod:`jaxmark.evaluate.trials`). A run of the scheme alone writes exactly
what it wrote before there were methods.

Jobs: per (mesh, trial) one embedding at the main strength, which unlocks the
trial's attack jobs (one per attack); per (mesh, trial < mrms_trials, c) one
embedding for Table II. Attack jobs run before pending embeddings, so trials
complete early. Backends: ``workers == 1`` runs inline in this process;
``workers > 1`` a ``concurrent.futures.ProcessPoolExecutor`` with the spawn
context; ``scheduler="HOST:PORT"`` a ``dask.distributed`` cluster (dask is
imported only then). Only this process writes the files.
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import hashlib
import json
import multiprocessing
import os
import sys
import time
import traceback
from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from jaxmark.evaluate import trials as T
from jaxmark.evaluate.store import DEFAULT_METHOD, RecordStore, _clean, method_role
from jaxmark.evaluate.summary import collect_cells, summarize, timing_summary
from jaxmark.evaluate.tables import (
    METHOD_LABELS,
    baseline_mrms_table,
    ber_table,
    details_table,
    table_one,
    table_two,
    timing_table,
)

__all__ = ["EvalConfig", "EvalError", "RunResult", "resolve_baselines", "run_evaluation"]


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


# ---------------------------------------------------------------------------
# Meshes, run settings, cache
# ---------------------------------------------------------------------------


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _load_meshes(paths: Sequence[str]):
    from jaxmark.mesh.io import load_mesh

    out = {}
    for p in paths:
        path = Path(p)
        name = path.stem
        if name in out:
            raise EvalError(f"two meshes are named {name!r}; rename one file")
        mesh = load_mesh(path)
        out[name] = (np.asarray(mesh.vertices), np.asarray(mesh.faces), _sha256(path))
    return out


def _atomic_write_text(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    with open(tmp, "w", encoding="utf-8") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def code_digest() -> str:
    """SHA-256 (16 hex digits) of the package sources that make the records: every
    ``jaxmark/**/*.py`` except this harness and the CLI."""
    root = Path(__file__).resolve().parents[1]
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root).as_posix()
        if rel.startswith("evaluate/") or rel == "cli.py":
            continue
        h.update(rel.encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()[:16]


def _check_run_file(out: Path, settings: T.Settings, shas: dict, baselines=None) -> None:
    """Create or check ``run.json``: same settings, mesh files and baseline parameters
    (``baselines``: method -> BaselineMethod), or EvalError.

    A different :func:`code_digest` (the scheme's code changed since the stored
    records were made) is only warned about on stderr: the run goes on, mixing
    records of two versions of the code.
    """
    path = out / "run.json"
    fp = settings.fingerprint()
    meshes = dict(shas)
    code = code_digest()
    if path.exists():
        old = json.loads(path.read_text())
        if old.get("settings") != _clean(fp):
            diff = sorted(k for k in fp if _clean(fp[k]) != old.get("settings", {}).get(k))
            raise EvalError(
                f"{out} holds a run with other settings ({', '.join(diff)}); "
                "use another --out or the same settings"
            )
        for name, sha in old.get("meshes", {}).items():
            if name in meshes and meshes[name] != sha:
                raise EvalError(f"{out} holds a run on another file named {name!r}")
            meshes.setdefault(name, sha)
        for name, bl in (baselines or {}).items():
            prev = old.get("baselines", {}).get(name)
            if prev is not None and prev != _clean(dataclasses.asdict(bl.params)):
                raise EvalError(
                    f"{out} holds a {name} run with other parameters; use another --out "
                    "or the same parameters"
                )
        if old.get("code") not in (None, code):
            print(
                f"jaxmark evaluate: warning: the scheme's code changed since {out} was "
                f"started (code digest {old.get('code')} -> {code}); the stored records "
                "stay as they are. Use another --out for a clean run.",
                file=sys.stderr,
            )
    doc = {"settings": _clean(fp), "meshes": meshes, "code": code}
    known = dict(old.get("baselines", {})) if path.exists() else {}
    for name, bl in (baselines or {}).items():
        known[name] = _clean(dataclasses.asdict(bl.params))
    if known:
        doc["baselines"] = known
    _atomic_write_text(path, json.dumps(doc, indent=1))


def _cache_path(cache: Path, mesh: str, sha: str, trial: int, settings: T.Settings) -> Path:
    """The cached marked mesh of (mesh file, trial): a function of the file, the run
    seed (which fixes the key) and the scheme's parameters only."""
    blob = json.dumps({"mesh": sha, "trial": trial, "seed": settings.seed,
                       "params": _clean(settings.params.to_dict())},
                      sort_keys=True)  # fmt: skip
    return cache / f"{mesh}-t{trial}-{hashlib.sha256(blob.encode()).hexdigest()[:16]}.npz"


def _baseline_cache_path(cache: Path, mesh: str, sha: str, trial: int, settings: T.Settings,
                         baseline) -> Path:  # fmt: skip
    """The cached marked mesh of a baseline's (mesh file, trial): a function of the
    file, the run seed and the baseline's parameters only."""
    blob = json.dumps({"mesh": sha, "trial": trial, "seed": settings.seed,
                       "method": baseline.name,
                       "params": _clean(dataclasses.asdict(baseline.params))},
                      sort_keys=True)  # fmt: skip
    digest = hashlib.sha256(blob.encode()).hexdigest()[:16]
    return cache / f"{mesh}-{baseline.name}-t{trial}-{digest}.npz"


def _job_cache_path(cache: Path, job, meshes: dict) -> Path:
    sha = meshes[job.mesh][2]
    if job.method == DEFAULT_METHOD:
        return _cache_path(cache, job.mesh, sha, job.trial, job.settings)
    return _baseline_cache_path(cache, job.mesh, sha, job.trial, job.settings, job.baseline)


def _save_marked(path: Path, vertices: np.ndarray) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    with open(tmp, "wb") as fh:
        np.savez(fh, vertices=vertices)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def _load_marked(path: Path, n_vertices: int) -> np.ndarray | None:
    if not path.exists():
        return None
    try:
        with np.load(path) as z:
            v = np.array(z["vertices"])
    except (OSError, ValueError, KeyError):
        return None
    return v if v.shape == (n_vertices, 3) else None


# ---------------------------------------------------------------------------
# Backends
# ---------------------------------------------------------------------------


class _Inline:
    """Runs each job at submit time, in this process (KeyboardInterrupt passes through)."""

    capacity = 1
    name = "inline"

    def submit(self, fn, *args):
        fut = cf.Future()
        try:
            fut.set_result(getattr(T, fn)(*args))
        except Exception as exc:  # noqa: BLE001 (reported as a failed job)
            fut.set_exception(exc)
        return fut

    def share(self, x):
        return x

    def wait_first(self, futures):
        return set(futures)

    def close(self, cancel=False):
        pass


def _call(fn, *args):
    """Worker-side trampoline: look the job function up by name in the trials module."""
    return getattr(T, fn)(*args)


class _Pool:
    """A spawn-context process pool."""

    def __init__(self, workers: int):
        self.capacity = 2 * workers
        self.name = f"processes ({workers})"
        self.pool = cf.ProcessPoolExecutor(
            max_workers=workers, mp_context=multiprocessing.get_context("spawn")
        )

    def submit(self, fn, *args):
        return self.pool.submit(_call, fn, *args)

    def share(self, x):
        return x

    def wait_first(self, futures):
        return cf.wait(futures, return_when=cf.FIRST_COMPLETED).done

    def close(self, cancel=False):
        if cancel:
            procs = list(getattr(self.pool, "_processes", {}).values())
            self.pool.shutdown(wait=False, cancel_futures=True)
            for p in procs:
                p.terminate()
        else:
            self.pool.shutdown(wait=True)


class _Dask:
    """A dask.distributed client (imported only here)."""

    def __init__(self, address: str):
        try:
            from dask.distributed import Client
        except ImportError as exc:
            raise EvalError(
                "--scheduler needs dask.distributed: pip install 'dask[distributed]'"
            ) from exc
        self.client = Client(address)
        threads = sum(self.client.nthreads().values()) or 1
        self.capacity = 2 * threads
        self.name = f"dask ({address}, {threads} threads)"

    def submit(self, fn, *args):
        return self.client.submit(_call, fn, *args, pure=False)

    def share(self, x):
        return self.client.scatter(x)

    def wait_first(self, futures):
        from dask.distributed import wait

        return set(wait(list(futures), return_when="FIRST_COMPLETED").done)

    def close(self, cancel=False):
        self.client.close()


def _backend(config: EvalConfig, n_jobs: int):
    """Dask with a scheduler; inline for ``workers == 1`` (or one CPU); else a pool of
    min(workers, n_jobs) processes."""
    if config.scheduler:
        return _Dask(config.scheduler)
    workers = config.workers or (os.cpu_count() or 1)
    if workers == 1:
        return _Inline()
    return _Pool(max(1, min(workers, n_jobs)))


# ---------------------------------------------------------------------------
# Progress
# ---------------------------------------------------------------------------


class _Progress:
    """tqdm when installed, else a one-line text bar on stderr; nothing when disabled."""

    def __init__(self, total: int, enabled: bool):
        self.total, self.done, self.enabled = total, 0, enabled
        self.t0 = time.perf_counter()
        self.bar = None
        if enabled:
            try:
                from tqdm import tqdm

                self.bar = tqdm(total=total, unit="job", file=sys.stderr, dynamic_ncols=True)
            except ImportError:
                self.bar = None

    def update(self, label: str) -> None:
        self.done += 1
        if not self.enabled:
            return
        if self.bar is not None:
            self.bar.set_postfix_str(label[:40], refresh=False)
            self.bar.update(1)
            return
        width = 30
        fill = width * self.done // max(self.total, 1)
        dt = time.perf_counter() - self.t0
        sys.stderr.write(
            f"\r[{'#' * fill}{'.' * (width - fill)}] {self.done}/{self.total} "
            f"{dt:.0f}s {label[:40]:40s}"
        )
        sys.stderr.flush()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
        elif self.enabled:
            sys.stderr.write("\n")


# ---------------------------------------------------------------------------
# The run
# ---------------------------------------------------------------------------


def _log_error(out: Path, job, exc: BaseException) -> dict:
    entry = {
        "job": job.label,
        "mesh": job.mesh,
        "trial": job.trial,
        "attack": getattr(job, "attack", T.EMBEDDING),
        "error": f"{type(exc).__name__}: {exc}",
        "traceback": "".join(traceback.format_exception(type(exc), exc, exc.__traceback__)),
        "time": time.strftime("%Y-%m-%dT%H:%M:%S"),
    }
    with open(out / "errors.jsonl", "a", encoding="utf-8") as fh:
        fh.write(json.dumps(entry) + "\n")
        fh.flush()
        os.fsync(fh.fileno())
    return entry


def tables_markdown(summary: dict, config: EvalConfig) -> str:
    """The ``tables.md`` text: settings, Table I (both H0), Table II, details; and for
    each baseline method its sections (:func:`baseline_markdown`)."""
    methods = T.check_methods(config.methods)
    if methods == (DEFAULT_METHOD,):
        return _scheme_markdown(summary, config)
    parts = ["# Evaluation: " + ", ".join(methods), ""]
    if DEFAULT_METHOD in methods:
        text = _scheme_markdown(summary, config).split("\n", 1)[1]
        parts += [f"# {METHOD_LABELS[DEFAULT_METHOD]}: Tables I and II", text]
    baselines = resolve_baselines(config)
    for m in methods:
        if m != DEFAULT_METHOD:
            parts.append(baseline_markdown(m, summary["methods"][m], config, baselines[m]))
    return "\n".join(parts)


def baseline_markdown(method: str, msum: dict, config: EvalConfig, baseline) -> str:
    """A baseline's sections of ``tables.md``: Table I (EER of the bit correlation, both
    H0), the bit error rate per attack, the MRMS of its embeddings and the details."""
    s = config.settings
    p = baseline.params
    return "\n".join([
        f"# {METHOD_LABELS.get(method, method)}: `{method}`",
        "",
        f"{p.n_bits} bits, alpha = {p.alpha:g}, norms from the {p.centre} centroid, "
        f"delta_k = {p.delta_k:g}, {p.max_passes} passes at most; run seed {s.seed}. "
        f"Detection statistic: the correlation of the extracted and embedded bits "
        f"(2 matches / {p.n_bits} - 1), Pfa from the binomial tail. Per cell: "
        f"{config.trials} trials (keys); H0 per trial: {s.wrong_keys} wrong keys on the "
        f"attacked marked mesh and the right key on the attacked unmarked mesh, and "
        f"{s.h0_sequences} random payloads against the right key's extraction.",
        "",
        f"## {method}: Table I, EER of the bit correlation, H0 = wrong keys + unmarked mesh",
        "",
        table_one({"cells": msum["cells"]}, "full", paper=False),
        "",
        f"## {method}: Table I, H0 = random payloads against the right key's extraction",
        "",
        table_one({"cells": msum["cells"]}, "batch", paper=False),
        "",
        f"## {method}: bit error rate after each attack (mean over the trials, max)",
        "",
        ber_table(msum["cells"]),
        "",
        f"## {method}: MRMS of the embeddings (median, range)",
        "",
        baseline_mrms_table(msum["embeddings"]),
        "",
        f"## {method}: details per cell (D = bit correlation)",
        "",
        details_table({"cells": msum["cells"]}),
        "",
    ])  # fmt: skip


def _scheme_markdown(summary: dict, config: EvalConfig) -> str:
    s = config.settings
    p = s.params
    mt = config.mrms_trials if config.mrms_trials is not None else config.trials
    return "\n".join([
        "# Evaluation: Tables I and II",
        "",
        f"Scheme: K = {p.n_patches}, N_L = {p.n_low}, N_H = {p.n_high}, c = {p.strength:g}, "
        f"t_min = {p.t_min:g}; run seed {s.seed}.",
        f"Per cell (mesh x attack): {config.trials} trials (keys), each followed by the "
        f"attack with its own seed; H0 per trial: {s.wrong_keys} full wrong keys on the "
        f"attacked marked mesh and the right key on the attacked unmarked mesh "
        f"({config.trials * (s.wrong_keys + 1)} detections a cell), and "
        f"{s.h0_sequences} random watermark sequences against the right key's patches "
        f"({config.trials * s.h0_sequences} a cell). Table II: {mt} embeddings per "
        f"strength, MRMS over {s.mrms_samples} samples a side.",
        "",
        "## Table I: EER of D_L, H0 = full wrong keys + unmarked mesh, ours (paper)",
        "",
        table_one(summary, "full"),
        "",
        "## Table I, paper's protocol: H0 = random sequences on the right key's patches",
        "",
        table_one(summary, "batch"),
        "",
        "EER: Gaussian fit of each sample (Sec. V), computed in log space. † some H1",
        "detections placed no patch (D = NaN), left out of the fit: see the details.",
        "",
        "## Table II: median MRMS of the embeddings, ours (paper)",
        "",
        table_two(summary),
        "",
        "## Details per cell",
        "",
        details_table(summary),
        "",
    ])  # fmt: skip


def _plan_baseline(config, store, meshes, cache, baseline, out):
    """:func:`_plan`'s share for one baseline method (no Table II: its one alpha)."""
    s = config.settings
    method, alpha = baseline.name, baseline.strength
    main_embeds, ready_attacks, waiting, marked = out
    role = method_role(method, T.baseline_embed_role(alpha))
    for name, (v, _, sha) in meshes.items():
        for t in range(config.trials):
            main_rec = store.get((name, T.EMBEDDING, t, role))
            jobs = []
            for a in config.attacks:
                missing = tuple(r for r in T.ROLES if (name, a, t, method_role(method, r))
                                not in store)  # fmt: skip
                if missing:
                    jobs.append(T.AttackJob(name, a, t, 0, s, missing, method, baseline))
            mv = None
            if jobs and main_rec is not None:
                mv = _load_marked(_baseline_cache_path(cache, name, sha, t, s, baseline), len(v))
            if main_rec is None or (jobs and mv is None):
                main_embeds.append(T.EmbedJob(name, t, alpha, s, True, method, baseline))
                waiting[(method, name, t)] = jobs
            elif jobs:
                marked[(method, name, t)] = mv
                ready_attacks.extend(jobs)


def _plan(config, store, meshes, cache, baselines=None):
    """The jobs still to run: main embeddings, ready attack jobs, Table II embeddings.

    ``waiting`` and ``marked`` are keyed by (method, mesh, trial)."""
    s = config.settings
    main_c = s.params.strength
    mt = config.mrms_trials if config.mrms_trials is not None else config.trials
    main_embeds, ready_attacks, table2 = [], [], []
    waiting: dict[tuple[str, str, int], list[T.AttackJob]] = {}
    marked: dict[tuple[str, str, int], np.ndarray] = {}
    methods = T.check_methods(config.methods)
    for method in methods:
        if method != DEFAULT_METHOD:
            _plan_baseline(config, store, meshes, cache, (baselines or {})[method],
                           (main_embeds, ready_attacks, waiting, marked))  # fmt: skip
    if DEFAULT_METHOD not in methods:
        return main_embeds, ready_attacks, table2, waiting, marked
    for name, (v, _, sha) in meshes.items():
        for t in range(max(config.trials, mt)):
            main_rec = store.get((name, T.EMBEDDING, t, T.embed_role(main_c)))
            attempt = None if main_rec is None else int(main_rec["key_attempt"])
            jobs = []
            if t < config.trials:
                for a in config.attacks:
                    missing = tuple(r for r in T.ROLES if (name, a, t, r) not in store)
                    if missing:
                        jobs.append(T.AttackJob(name, a, t, -1, s, missing))
            mv = None
            if jobs and main_rec is not None:
                mv = _load_marked(_cache_path(cache, name, sha, t, s), len(v))
            wanted = t < config.trials or (main_c in config.strengths and t < mt)
            if (main_rec is None and wanted) or (jobs and mv is None):
                main_embeds.append(T.EmbedJob(name, t, main_c, s, keep=t < config.trials))
                waiting[(DEFAULT_METHOD, name, t)] = jobs
            elif jobs:
                marked[(DEFAULT_METHOD, name, t)] = mv
                ready_attacks.extend(dataclasses.replace(j, key_attempt=attempt) for j in jobs)
            if t < mt:
                for c in config.strengths:
                    if c != main_c and (name, T.EMBEDDING, t, T.embed_role(c)) not in store:
                        table2.append(T.EmbedJob(name, t, c, s, keep=False))
    return main_embeds, ready_attacks, table2, waiting, marked


def run_evaluation(config: EvalConfig) -> RunResult:
    """Run (or resume) an evaluation; see the module docstring. Returns a :class:`RunResult`.

    Raises EvalError on a settings clash; KeyboardInterrupt passes through after
    the pending work is cancelled (everything finished so far is stored).
    """
    t_start = time.perf_counter()
    if config.trials < 1:
        raise EvalError("need at least one trial")
    baselines = resolve_baselines(config)
    out = Path(config.out)
    out.mkdir(parents=True, exist_ok=True)
    cache = Path(config.cache_dir) if config.cache_dir else out / "cache"
    meshes = _load_meshes(config.meshes)
    _check_run_file(out, config.settings, {n: m[2] for n, m in meshes.items()}, baselines)
    store = RecordStore(out / "records.jsonl")
    n_before = len(store)
    main_embeds, ready_attacks, table2, waiting, marked = _plan(
        config, store, meshes, cache, baselines
    )
    n_jobs = len(main_embeds) + len(ready_attacks) + len(table2)
    n_jobs += sum(len(v) for v in waiting.values())
    failures: list[dict] = []
    progress = _Progress(n_jobs, config.progress and n_jobs > 0)
    backend = _backend(config, n_jobs) if n_jobs else None
    q_attack, q_main, q_t2 = deque(ready_attacks), deque(main_embeds), deque(table2)
    remaining = {k: 0 for k in marked}
    for j in ready_attacks:
        remaining[(j.method, j.mesh, j.trial)] += 1
    inflight: dict = {}
    shared: dict = {}

    def mesh_args(name):
        if name not in shared:
            v, f, _ = meshes[name]
            shared[name] = (backend.share(v), backend.share(f))
        return shared[name]

    def submit_next() -> bool:
        for q in (q_attack, q_main, q_t2):
            if q:
                job = q.popleft()
                v, f = mesh_args(job.mesh)
                if isinstance(job, T.AttackJob):
                    key = (job.method, job.mesh, job.trial)
                    if config.scheduler and isinstance(marked[key], np.ndarray):
                        marked[key] = backend.share(marked[key])
                    inflight[backend.submit("run_job", job, v, f, marked[key])] = job
                else:
                    inflight[backend.submit("run_job", job, v, f)] = job
                return True
        return False

    def finished(fut, job):
        try:
            records, mv = fut.result()
        except Exception as exc:  # noqa: BLE001 (a failed job: logged, the run goes on)
            failures.append(_log_error(out, job, exc))
            if isinstance(job, T.EmbedJob) and job.keep:
                for dep in waiting.pop((job.method, job.mesh, job.trial), []):
                    failures.append(_log_error(out, dep, RuntimeError("its embedding failed")))
                    progress.update(dep.label)
            progress.update(job.label)
            return
        for r in records:
            store.append(r)
        if isinstance(job, T.EmbedJob) and job.keep:
            key = (job.method, job.mesh, job.trial)
            _save_marked(_job_cache_path(cache, job, meshes), mv)
            deps = waiting.pop(key, [])
            if deps:
                attempt = int(records[0]["key_attempt"])
                marked[key] = mv
                remaining[key] = len(deps)
                q_attack.extend(dataclasses.replace(d, key_attempt=attempt) for d in deps)
        elif isinstance(job, T.AttackJob):
            key = (job.method, job.mesh, job.trial)
            remaining[key] -= 1
            if remaining[key] == 0:
                marked.pop(key, None)
        progress.update(job.label)

    interrupted = False
    try:
        while backend is not None:
            while len(inflight) < backend.capacity and submit_next():
                pass
            if not inflight:
                break
            for fut in backend.wait_first(list(inflight)):
                finished(fut, inflight.pop(fut))
    except KeyboardInterrupt:
        interrupted = True
        raise
    finally:
        progress.close()
        if backend is not None:
            backend.close(cancel=interrupted)
        store.close()

    new_records = len(RecordStore(out / "records.jsonl")) - n_before
    res = _finish(config, out, meshes, new_records, failures, t_start, baselines)
    res.backend = backend.name if backend is not None else None
    return res


def _finish(config, out, meshes, new_records, failures, t_start, baselines=None) -> RunResult:
    store = RecordStore(out / "records.jsonl")
    records = list(store)
    store.close()
    names = list(meshes)
    methods = T.check_methods(config.methods)
    baselines = resolve_baselines(config) if baselines is None else baselines
    mt = config.mrms_trials if config.mrms_trials is not None else config.trials
    summary = summarize(records, names, config.attacks, config.trials, config.strengths, mt,
                        methods, {m: (b.strength,) for m, b in baselines.items()})  # fmt: skip
    files = []
    path = out / "summary.json"
    _atomic_write_text(path, json.dumps(_clean(summary), indent=1, sort_keys=True) + "\n")
    files.append(path)
    path = out / "tables.md"
    _atomic_write_text(path, tables_markdown(summary, config))
    files.append(path)
    timings = timing_summary(records, config.settings.params.strength)
    text = "# Measured seconds (medians over the stored records)\n\n" + timing_table(timings)
    if methods != (DEFAULT_METHOD,):
        all_timings = {DEFAULT_METHOD: timings} if DEFAULT_METHOD in methods else {}
        text = "# Measured seconds (medians over the stored records)\n"
        for m in methods:
            if m != DEFAULT_METHOD:
                all_timings[m] = timing_summary(records, baselines[m].strength, m)
            text += f"\n## {m}\n\n" + timing_table(all_timings[m]) + "\n"
        timings = all_timings
    path = out / "timings.md"
    _atomic_write_text(path, text.rstrip("\n") + "\n")
    files.append(path)
    _atomic_write_text(out / "timings.json", json.dumps(_clean(timings), indent=1) + "\n")
    files.append(out / "timings.json")
    if config.plots and DEFAULT_METHOD in methods:
        try:
            from jaxmark.evaluate.plots import write_plots

            cells = collect_cells(records, names, config.attacks, config.trials)
            files.extend(write_plots(cells, out / "plots"))
        except ImportError:
            print("jaxmark evaluate: matplotlib is not installed; plots skipped", file=sys.stderr)
    return RunResult(summary, new_records, failures, files, time.perf_counter() - t_start)
