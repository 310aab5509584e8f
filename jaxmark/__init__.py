"""jaxmark: blind robust 3D mesh watermarking in oblate spheroidal harmonics.

After Konstantinides, Mademlis, Daras, Mitkas and Strintzis, "Blind Robust
3D-Mesh Watermarking Based on Oblate Spheroidal Harmonics", IEEE Trans.
Multimedia 11(1), 2009.

Importing jaxmark turns on JAX's float64 mode (``jax_enable_x64``): every
array the package makes is float64 unless a caller asks otherwise. It also
keeps XLA's compiled kernels in a persistent cache (``~/.cache/jaxmark/xla``;
``JAXMARK_CACHE_DIR`` moves it, ``JAXMARK_CACHE_DIR=off`` turns it off), and beside it
their executables, which a new process reads without tracing
(:mod:`jaxmark.kernel_cache`). The public names below are imported on first use.
"""

from typing import TYPE_CHECKING

import jax

jax.config.update("jax_enable_x64", True)


def _persistent_compilation_cache() -> None:
    """Keep XLA's compiled kernels on disk, so that a new process (every ``jaxmark``
    command) loads the analysis kernels instead of compiling them again.

    The folder is ``$JAXMARK_CACHE_DIR``, else ``$XDG_CACHE_HOME/jaxmark/xla``, else
    ``~/.cache/jaxmark/xla``; ``JAXMARK_CACHE_DIR=off`` turns it off, and a cache the
    user configured in JAX already is left alone. Every kernel is kept, however fast it
    compiled (JAX's default keeps only those that took over 1 s, which on CPU left most
    of a detection's kernels to be compiled again by each process), unless the user set
    ``JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS`` or ``..._MIN_ENTRY_SIZE_BYTES``. A
    folder that cannot be created is no cache; one that can be read but not written is
    read and never written (JAX warns, never fails, if an entry cannot be read or
    written). Cached kernels are the same compiled code, so results stay bit-identical
    (``tests/test_cold_start.py``).
    """
    import os

    if jax.config.jax_compilation_cache_dir:
        return
    path = os.environ.get("JAXMARK_CACHE_DIR")
    if path is not None and path.strip().lower() in ("off", "0", "none", "false", "no", ""):
        return
    if path is None:
        base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
        path = os.path.join(base, "jaxmark", "xla")
    try:
        os.makedirs(path, exist_ok=True)
        readable = os.access(path, os.R_OK | os.X_OK)
        writable = os.access(path, os.W_OK)
    except (OSError, ValueError):
        return
    if not readable:
        return
    if "JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS" not in os.environ:
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0 if writable else 1e9)
    if "JAX_PERSISTENT_CACHE_MIN_ENTRY_SIZE_BYTES" not in os.environ:
        jax.config.update("jax_persistent_cache_min_entry_size_bytes", -1)
    jax.config.update("jax_compilation_cache_dir", path)


_persistent_compilation_cache()

__version__ = "0.1.0"

# The public names, imported on first use (PEP 562), so that ``import jaxmark`` and a
# command that needs little (``jaxmark --help``, ``jaxmark demo``) do not pay for what
# they do not use: name -> the module that defines it.
_LAZY = {
    "detect_many": "jaxmark.batch",
    "Mesh": "jaxmark.mesh.io",
    "MeshError": "jaxmark.mesh.io",
    "load_mesh": "jaxmark.mesh.io",
    "save_mesh": "jaxmark.mesh.io",
    "bumpy_blob": "jaxmark.mesh.procedural",
    "bumpy_torus": "jaxmark.mesh.procedural",
    "SmoothingParams": "jaxmark.mesh.smoothing",
    "PatchError": "jaxmark.scheme.analysis",
    "EmbeddingError": "jaxmark.scheme.embedder",
    "derive_key": "jaxmark.scheme.keys",
    "key_streams": "jaxmark.scheme.keys",
    "Params": "jaxmark.scheme.params",
    "Detection": "jaxmark.scheme.watermark",
    "EmbedTrace": "jaxmark.scheme.watermark",
    "detect": "jaxmark.scheme.watermark",
    "embed": "jaxmark.scheme.watermark",
}

__all__ = [
    "Detection",
    "EmbedTrace",
    "Mesh",
    "MeshError",
    "Params",
    "EmbeddingError",
    "PatchError",
    "SmoothingParams",
    "bumpy_blob",
    "bumpy_torus",
    "derive_key",
    "detect",
    "detect_many",
    "embed",
    "key_streams",
    "load_mesh",
    "save_mesh",
]


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'jaxmark' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # later look-ups skip this function
    return value


def __dir__():
    return sorted(set(globals()) | set(_LAZY))


if TYPE_CHECKING:  # for type checkers and IDEs: the names as they resolve
    from jaxmark.batch import detect_many  # noqa: F401
    from jaxmark.mesh.io import Mesh, MeshError, load_mesh, save_mesh  # noqa: F401
    from jaxmark.mesh.procedural import bumpy_blob, bumpy_torus  # noqa: F401
    from jaxmark.mesh.smoothing import SmoothingParams  # noqa: F401
    from jaxmark.scheme.analysis import PatchError  # noqa: F401
    from jaxmark.scheme.embedder import EmbeddingError  # noqa: F401
    from jaxmark.scheme.keys import derive_key, key_streams  # noqa: F401
    from jaxmark.scheme.params import Params  # noqa: F401
    from jaxmark.scheme.watermark import Detection, EmbedTrace, detect, embed  # noqa: F401
