"""Where the evaluation's jobs run: inline, on a local process pool or on a Dask
cluster (dask imported only then), and the progress bar.

Each backend runs ``trials.<fn>(*args)`` for a function named by string (the
worker looks it up in :mod:`jaxmark.evaluate.trials`, so that a worker process
imports the job code itself) and hands back futures.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import os
import sys
import time

from jaxmark.evaluate import trials as T
from jaxmark.evaluate.config import EvalConfig, EvalError

__all__ = ["DaskCluster", "Inline", "ProcessPool", "Progress", "make_backend"]


class Inline:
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


class ProcessPool:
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


class DaskCluster:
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


def make_backend(config: EvalConfig, n_jobs: int):
    """Dask with a scheduler; inline for ``workers == 1`` (or one CPU); else a pool of
    min(workers, n_jobs) processes."""
    if config.scheduler:
        return DaskCluster(config.scheduler)
    workers = config.workers or (os.cpu_count() or 1)
    if workers == 1:
        return Inline()
    return ProcessPool(max(1, min(workers, n_jobs)))


# ---------------------------------------------------------------------------
# Progress
# ---------------------------------------------------------------------------


class Progress:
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
