"""Compiled kernels kept on disk, so that a new process neither traces nor lowers them.

JAX's persistent compilation cache keeps XLA's executables, but it finds one by its
StableHLO: each new process still traces every kernel's Python function and lowers it
before it can look the executable up (1.2-1.5 s of a 5.5 s ``jaxmark detect`` of the
bunny, a new process with the cache warm). :func:`kernel` is ``jax.jit`` with one more
level in front: the first call of a signature in a process (the arguments' shapes,
dtypes and weak types, their pytree structure and the static arguments) looks for that
executable in the executables folder and calls it without tracing; on a miss it
compiles as ``jax.jit`` does and writes what XLA compiled there (atomically), for the
next process (zlib-compressed: a fifth of the size, 4.2 -> 0.9 MB for a bunny detection's 12
kernels).

* The folder is the compilation cache's with ``-executables`` appended (so
  ``JAXMARK_CACHE_DIR=off`` turns both off); where no compilation cache is set, a
  kernel is plain ``jax.jit``, and a folder that cannot be written is only read (a
  failed write is not an error).
* An entry's name hashes the signature with the kernel's module and name, the source
  of every jaxmark module, the versions of JAX and jaxlib, the backend, the device and
  the CPU's model and flags, ``jax_enable_x64`` and ``XLA_FLAGS``: code or a machine
  that could compile differently finds nothing. Nothing is ever evicted: the entries of
  an older jaxmark or JAX stay until the folder is removed (as JAX's own cache does by
  default).
* Only an executable XLA compiled in this process is written: on CPU one that JAX's own
  cache loaded does not serialize whole (a later process failed with "Function ...
  not found"). An entry that cannot be read, or whose first call fails, is removed and
  the kernel runs as ``jax.jit``; so do calls under a transformation (tracers: ``grad``,
  ``vmap``, an enclosing ``jit``), arguments other than arrays and scalars, static
  arguments other than numbers, strings and tuples of them, and anything but one CPU
  device (the cold start this saves is a command line's, on the CPU).

The executables are the compiled code ``jax.jit`` would run, so results are the same to
the bit (``tests/test_kernel_cache.py``). Like JAX's cache, loading an entry runs code
from the folder: it must be the user's own.
"""

from __future__ import annotations

import functools
import hashlib
import inspect
import os
import pickle
import platform
import threading
import time
import zlib
from pathlib import Path

import jax
import numpy as np

SUFFIX = "-executables"
LOAD_EVENT = "/jaxmark/kernel_cache/load_duration"
"""The ``jax.monitoring`` duration event of each executable read from the folder."""
_STATIC = (type(None), bool, int, float, str)
_lock = threading.Lock()
_hits = [0]  # compilation-cache hits seen so far (the listener below)
_state: dict = {}


class _Fallback(Exception):
    """The call is not one this cache takes: run it as jax.jit."""


def _on_event(event, **_):
    if event == "/jax/compilation_cache/cache_hits":
        _hits[0] += 1


def _folder() -> Path | None:
    """The executables folder, or None (no compilation cache, or several devices)."""
    if "folder" not in _state:
        base = jax.config.jax_compilation_cache_dir
        set_folder(Path(str(base).rstrip("/\\") + SUFFIX) if base else None)
    return _state["folder"]


def set_folder(path) -> None:
    """Keep the executables in folder ``path`` from now on (None: every kernel is plain
    ``jax.jit``); what each kernel already holds in memory stays. The default is the
    compilation cache's folder with ``-executables`` appended."""
    if path is not None and (jax.device_count() != 1 or jax.devices()[0].platform != "cpu"):
        path = None  # several devices, or an accelerator: plain jax.jit
    if path is not None and not _state.get("listening"):
        jax.monitoring.register_event_listener(_on_event)
        _state["listening"] = True
    _state["folder"] = None if path is None else Path(path)


def _fingerprint() -> str:
    """What besides the signature decides the compiled code (the module docstring)."""
    if "fingerprint" not in _state:
        import jaxlib

        h = hashlib.sha256()
        root = Path(__file__).resolve().parent
        for path in sorted(root.rglob("*.py")):
            h.update(str(path.relative_to(root)).encode())
            h.update(path.read_bytes())
        dev = jax.devices()[0]
        cpu = ""
        try:
            with open("/proc/cpuinfo") as fh:
                cpu = "".join([ln for ln in fh if ln.startswith(("model name", "flags"))][:2])
        except OSError:
            cpu = platform.processor()
        for part in (
            jax.__version__,
            getattr(jaxlib, "__version__", ""),
            dev.platform,
            dev.client.platform_version,
            dev.device_kind,
            str(jax.config.jax_enable_x64),
            os.environ.get("XLA_FLAGS", ""),
            platform.machine(),
            cpu,
        ):
            h.update(b"\0" + str(part).encode())
        _state["fingerprint"] = h.hexdigest()
    return _state["fingerprint"]


def _leaf(x):
    if isinstance(x, jax.core.Tracer):
        raise _Fallback
    if isinstance(x, jax.Array):  # typed PRNG keys too (no weak_type)
        return (x.shape, str(x.dtype), bool(getattr(x, "weak_type", False)))
    if isinstance(x, np.ndarray):
        return (x.shape, x.dtype.name, False)
    if isinstance(x, (bool, int, float, complex)):
        return ((), type(x).__name__, True)
    if isinstance(x, np.generic):
        return ((), x.dtype.name, False)
    raise _Fallback


def _static(v):
    if isinstance(v, tuple):
        return tuple(_static(a) for a in v)
    if type(v) in _STATIC:
        return (type(v).__name__, repr(v))
    raise _Fallback


def kernel(fun=None, *, static_argnums=None, static_argnames=None):
    """``jax.jit(fun, static_argnums=..., static_argnames=...)``, whose executables a
    new process loads from disk without tracing (the module docstring). Usable as a
    decorator, bare or through ``functools.partial``."""
    if fun is None:
        return functools.partial(
            kernel, static_argnums=static_argnums, static_argnames=static_argnames
        )
    # As jax.jit: where only one of the two is given, the other follows from it.
    jitted = jax.jit(fun, static_argnums=static_argnums, static_argnames=static_argnames)
    nums = {static_argnums} if isinstance(static_argnums, int) else set(static_argnums or ())
    names = {static_argnames} if isinstance(static_argnames, str) else set(static_argnames or ())
    params = list(inspect.signature(fun).parameters)
    nums |= {params.index(n) for n in names if n in params}
    names |= {params[i] for i in nums if i < len(params)}
    name = f"{fun.__module__}.{fun.__qualname__}"
    entries: dict = {}  # signature -> [compiled, checked, path] or None (run as jax.jit)

    def signature(args, kwargs):
        dyn = tuple(a for i, a in enumerate(args) if i not in nums)
        dkw = {k: v for k, v in kwargs.items() if k not in names}
        leaves, tree = jax.tree.flatten((dyn, dkw))
        static = (
            tuple((i, _static(a)) for i, a in enumerate(args) if i in nums),
            tuple(sorted((k, _static(v)) for k, v in kwargs.items() if k in names)),
        )
        return (tuple(_leaf(x) for x in leaves), str(tree), static), dyn, dkw

    def load_or_compile(key, folder, args, kwargs):
        digest = hashlib.sha256(repr((name, key, _fingerprint())).encode()).hexdigest()[:40]
        path = folder / f"{fun.__name__}-{digest}.jaxexe"
        from jax.experimental import serialize_executable

        if path.exists():
            try:
                t = time.perf_counter()
                payload, in_tree, out_tree = pickle.loads(zlib.decompress(path.read_bytes()))
                exe = serialize_executable.deserialize_and_load(payload, in_tree, out_tree)
                jax.monitoring.record_event_duration_secs(LOAD_EVENT, time.perf_counter() - t)
                return [exe, False, path]
            except Exception:
                _remove(path)
        lowered = jitted.lower(*args, **kwargs)
        # An option that changes nothing XLA:CPU generates (where a GPU compile would
        # write its autotuning results) gives the entry a key of its own in JAX's cache,
        # so that XLA compiles it here; only where that key is there too (this entry's
        # file was lost) is it compiled once more under a key never used.
        for tag in (digest, f"{digest}-{os.getpid()}-{time.time_ns()}"):
            before = _hits[0]
            opts = {"xla_gpu_dump_autotune_results_to": f"/nonexistent/jaxmark-entry-{tag}"}
            compiled = lowered.compile(compiler_options=opts)
            if _hits[0] == before:
                break
        if _hits[0] == before:  # XLA compiled it here (see the module docstring)
            try:
                data = zlib.compress(pickle.dumps(serialize_executable.serialize(compiled)), 1)
                folder.mkdir(parents=True, exist_ok=True)
                tmp = path.with_name(f"{path.name}.{os.getpid()}.{threading.get_ident()}.tmp")
                tmp.write_bytes(data)
                os.replace(tmp, path)
            except Exception:
                pass
        return [compiled, True, path]

    @functools.wraps(fun)
    def call(*args, **kwargs):
        folder = _folder()
        if folder is None:
            return jitted(*args, **kwargs)
        try:
            key, dyn, dkw = signature(args, kwargs)
        except Exception:  # _Fallback, or anything this cache does not know
            return jitted(*args, **kwargs)
        entry = entries.get(key, False)
        if entry is False:
            with _lock:
                try:
                    entry = load_or_compile(key, folder, args, kwargs)
                except Exception:
                    entry = None
                entries[key] = entry
        if entry is None:
            return jitted(*args, **kwargs)
        if entry[1]:
            return entry[0](*dyn, **dkw)
        try:  # the first call of an executable read from disk
            out = entry[0](*dyn, **dkw)
            jax.block_until_ready(out)
        except Exception:
            entries[key] = None
            _remove(entry[2])
            return jitted(*args, **kwargs)
        entry[1] = True
        return out

    call.lower = jitted.lower
    call.jitted = jitted
    call._cache_size = lambda: len(entries) if _folder() is not None else jitted._cache_size()
    return call


def _remove(path: Path) -> None:
    try:
        path.unlink()
    except OSError:
        pass
