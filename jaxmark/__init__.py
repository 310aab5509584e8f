"""jaxmark: blind robust 3D mesh watermarking in oblate spheroidal harmonics.

Importing jaxmark turns on JAX's float64 mode (``jax_enable_x64``): every
array the package makes is float64 unless a caller asks otherwise.
"""

import jax

jax.config.update("jax_enable_x64", True)

__version__ = "0.1.0"
