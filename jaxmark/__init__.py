"""jaxmark: blind robust 3D mesh watermarking in oblate spheroidal harmonics.

After Konstantinides, Mademlis, Daras, Mitkas and Strintzis, "Blind Robust
3D-Mesh Watermarking Based on Oblate Spheroidal Harmonics", IEEE Trans.
Multimedia 11(1), 2009.

Importing jaxmark turns on JAX's float64 mode (``jax_enable_x64``): every
array the package makes is float64 unless a caller asks otherwise. It also
keeps XLA's compiled kernels in a persistent cache (``~/.cache/jaxmark/xla``;
``JAXMARK_CACHE_DIR`` moves it, ``JAXMARK_CACHE_DIR=off`` turns it off).
"""

import jax

jax.config.update("jax_enable_x64", True)


def _persistent_compilation_cache() -> None:
    """Keep XLA's compiled kernels on disk, so that a new process (every ``jaxmark``
    command) loads the analysis kernels instead of compiling them again (about 17 s
    -> 3 s for the fused quadrature at degree 12, measured at load 7).

    The folder is ``$JAXMARK_CACHE_DIR``, else ``$XDG_CACHE_HOME/jaxmark/xla``, else
    ``~/.cache/jaxmark/xla``; ``JAXMARK_CACHE_DIR=off`` turns it off, and a cache the
    user configured in JAX already is left alone. Cached kernels are the same
    compiled code, so results stay bit-identical.
    """
    import os

    if jax.config.jax_compilation_cache_dir:
        return
    path = os.environ.get("JAXMARK_CACHE_DIR")
    if path is not None and path.strip().lower() in ("off", "0", "none", ""):
        return
    if path is None:
        base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
        path = os.path.join(base, "jaxmark", "xla")
    try:
        os.makedirs(path, exist_ok=True)
        if not os.access(path, os.W_OK):
            return
    except OSError:
        return
    jax.config.update("jax_compilation_cache_dir", path)


_persistent_compilation_cache()

from jaxmark.batch import detect_many  # noqa: E402
from jaxmark.mesh.io import Mesh, MeshError, load_mesh, save_mesh  # noqa: E402
from jaxmark.mesh.procedural import bumpy_blob, bumpy_torus  # noqa: E402
from jaxmark.mesh.smoothing import SmoothingParams  # noqa: E402
from jaxmark.scheme.analysis import PatchError  # noqa: E402
from jaxmark.scheme.embedder import EmbeddingError  # noqa: E402
from jaxmark.scheme.keys import derive_key, key_streams  # noqa: E402
from jaxmark.scheme.params import Params  # noqa: E402
from jaxmark.scheme.watermark import Detection, EmbedTrace, detect, embed  # noqa: E402

__version__ = "0.1.0"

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
