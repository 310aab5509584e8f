"""jaxmark: blind robust 3D mesh watermarking in oblate spheroidal harmonics.

After Konstantinides, Mademlis, Daras, Mitkas and Strintzis, "Blind Robust
3D-Mesh Watermarking Based on Oblate Spheroidal Harmonics", IEEE Trans.
Multimedia 11(1), 2009.

Importing jaxmark turns on JAX's float64 mode (``jax_enable_x64``): every
array the package makes is float64 unless a caller asks otherwise.
"""

import jax

jax.config.update("jax_enable_x64", True)

from jaxmark.mesh.io import Mesh, MeshError, load_mesh, save_mesh  # noqa: E402
from jaxmark.mesh.procedural import bumpy_blob, bumpy_torus  # noqa: E402
from jaxmark.mesh.smoothing import SmoothingParams  # noqa: E402
from jaxmark.scheme.analysis import PatchError  # noqa: E402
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
    "PatchError",
    "SmoothingParams",
    "bumpy_blob",
    "bumpy_torus",
    "derive_key",
    "detect",
    "embed",
    "key_streams",
    "load_mesh",
    "save_mesh",
]
