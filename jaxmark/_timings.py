"""Where a command's wall time goes: ``jaxmark embed|detect|demo ... --timings``.

The command then prints one line on stderr when it ends::

    jaxmark timings: {"start_to_main_s": 2.1, "phases": {"import": 0.1, "load": 0.3,
    "work": 3.0, "output": 0.0}, "jax": {"trace_s": 0.7, ...}, "total_s": 5.5}

* ``start_to_main_s``: from the process's start (``/proc/self/stat``, 10 ms resolution;
  absent where there is no ``/proc``) to the command line's ``main``: the interpreter's
  start and the import of jaxmark, JAX, NumPy.
* ``phases``: the command's own steps, in order (``import`` is what the command imports
  on first use, ``load`` reads the mesh, ``work`` is the embedding or the detection,
  ``output``/``save`` prints or writes the result).
* ``jax``: what JAX reported (``jax.monitoring``) during the phases, summed: tracing the
  Python functions (``trace_s``), lowering them to StableHLO (``lower_s``), XLA's compile or
  the persistent cache's load (``compile_s``, which includes ``cache_read_s``), and the
  cache's hits and misses, and the kernels :mod:`jaxmark.kernel_cache` read from its
  folder (``executables_loaded``, ``executables_load_s``: these are neither traced,
  lowered nor looked up in JAX's cache). This time is inside ``work``; the rest of
  ``work`` is the work.
"""

from __future__ import annotations

import json
import os
import sys
import time
from collections import defaultdict
from contextlib import contextmanager

_EVENTS = {
    "/jax/core/compile/jaxpr_trace_duration": "trace_s",
    "/jax/core/compile/jaxpr_to_mlir_module_duration": "lower_s",
    "/jax/core/compile/backend_compile_duration": "compile_s",
    "/jax/compilation_cache/cache_retrieval_time_sec": "cache_read_s",
    "/jaxmark/kernel_cache/load_duration": "executables_load_s",
}
_COUNTS = {
    "/jax/core/compile/backend_compile_duration": "compiles",
    "/jax/compilation_cache/cache_hits": "cache_hits",
    "/jax/compilation_cache/cache_misses": "cache_misses",
    "/jaxmark/kernel_cache/load_duration": "executables_loaded",
}

_current: Timings | None = None
_listening = False


def since_process_start() -> float | None:
    """Seconds since this process started (Linux ``/proc``), or None where unknown."""
    try:
        with open("/proc/self/stat") as f:
            stat = f.read()
        start_ticks = int(stat.rsplit(")", 1)[1].split()[19])  # field 22, starttime
        return time.clock_gettime(time.CLOCK_BOOTTIME) - start_ticks / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError, AttributeError):
        return None


def _on_duration(event: str, duration: float, **_kwargs) -> None:
    if _current is not None:
        if event in _EVENTS:
            _current.jax[_EVENTS[event]] += duration
        if event in _COUNTS:
            _current.jax[_COUNTS[event]] += 1


def _on_event(event: str, **_kwargs) -> None:
    if _current is not None and event in _COUNTS:
        _current.jax[_COUNTS[event]] += 1


class Timings:
    """The phases of one command, and JAX's compile events while it runs."""

    def __init__(self) -> None:
        self.start_to_main_s = since_process_start()
        self.t0 = time.perf_counter()
        self.phases: dict[str, float] = {}
        self.jax: dict[str, float] = defaultdict(float)

    def activate(self) -> Timings:
        """Start receiving JAX's events (the listeners are registered once a process)."""
        global _current, _listening
        if not _listening:
            from jax import monitoring

            monitoring.register_event_duration_secs_listener(_on_duration)
            monitoring.register_event_listener(_on_event)
            _listening = True
        _current = self
        return self

    @contextmanager
    def phase(self, name: str):
        t = time.perf_counter()
        try:
            yield
        finally:
            self.phases[name] = self.phases.get(name, 0.0) + time.perf_counter() - t

    def report(self) -> dict:
        jax = {k: round(v, 4) if k.endswith("_s") else int(v) for k, v in self.jax.items()}
        for key in (*_EVENTS.values(), *_COUNTS.values()):
            jax.setdefault(key, 0.0 if key.endswith("_s") else 0)
        total = time.perf_counter() - self.t0
        out = {
            "start_to_main_s": None if self.start_to_main_s is None else round(
                self.start_to_main_s, 3),
            "phases": {k: round(v, 4) for k, v in self.phases.items()},
            "jax": jax,
            "main_s": round(total, 4),
        }  # fmt: skip
        if self.start_to_main_s is not None:
            out["total_s"] = round(self.start_to_main_s + total, 3)
        return out

    def print(self, file=None) -> None:
        global _current
        print("jaxmark timings: " + json.dumps(self.report()), file=file or sys.stderr)
        if _current is self:
            _current = None


class NoTimings:
    """What a command uses without ``--timings``: phases cost nothing, nothing is printed."""

    @contextmanager
    def phase(self, name: str):
        yield

    def print(self, file=None) -> None:
        pass
