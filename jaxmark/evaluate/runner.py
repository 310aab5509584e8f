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

import dataclasses
import time
from collections import deque
from pathlib import Path

import numpy as np

from jaxmark.evaluate import trials as T
from jaxmark.evaluate.backends import Progress, make_backend
from jaxmark.evaluate.config import EvalConfig, EvalError, RunResult, resolve_baselines
from jaxmark.evaluate.files import (
    baseline_cache_path,
    cache_path,
    check_run_file,
    code_digest,
    file_sha256,
    job_cache_path,
    load_marked,
    load_meshes,
    log_error,
    save_marked,
)
from jaxmark.evaluate.report import baseline_markdown, tables_markdown, write_outputs
from jaxmark.evaluate.store import DEFAULT_METHOD, RecordStore, method_role

__all__ = [
    "EvalConfig",
    "EvalError",
    "RunResult",
    "baseline_markdown",
    "code_digest",
    "file_sha256",
    "resolve_baselines",
    "run_evaluation",
    "tables_markdown",
]


# ---------------------------------------------------------------------------
# Planning
# ---------------------------------------------------------------------------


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
                mv = load_marked(baseline_cache_path(cache, name, sha, t, s, baseline), len(v))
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
                mv = load_marked(cache_path(cache, name, sha, t, s), len(v))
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


# ---------------------------------------------------------------------------
# The run
# ---------------------------------------------------------------------------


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
    meshes = load_meshes(config.meshes)
    check_run_file(out, config.settings, {n: m[2] for n, m in meshes.items()}, baselines)
    store = RecordStore(out / "records.jsonl")
    n_before = len(store)
    main_embeds, ready_attacks, table2, waiting, marked = _plan(
        config, store, meshes, cache, baselines
    )
    n_jobs = len(main_embeds) + len(ready_attacks) + len(table2)
    n_jobs += sum(len(v) for v in waiting.values())
    failures: list[dict] = []
    progress = Progress(n_jobs, config.progress and n_jobs > 0)
    backend = make_backend(config, n_jobs) if n_jobs else None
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
            failures.append(log_error(out, job, exc))
            if isinstance(job, T.EmbedJob) and job.keep:
                for dep in waiting.pop((job.method, job.mesh, job.trial), []):
                    failures.append(log_error(out, dep, RuntimeError("its embedding failed")))
                    progress.update(dep.label)
            progress.update(job.label)
            return
        for r in records:
            store.append(r)
        if isinstance(job, T.EmbedJob) and job.keep:
            key = (job.method, job.mesh, job.trial)
            save_marked(job_cache_path(cache, job, meshes), mv)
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
    res = write_outputs(config, out, meshes, new_records, failures, t_start, baselines)
    res.backend = backend.name if backend is not None else None
    return res
