"""jaxmark.spheroidal: the numerical core (knows nothing of meshes).

* :mod:`.coordinates` -- Jacobi ellipsoidal coordinates of the reference oblate spheroid
  (eqs 5-10).
* :mod:`.legendre` -- fully normalized associated Legendre functions and the real surface
  harmonics ``e_nm`` of eq. 12 (4-pi normalized, no Condon-Shortley phase); the flat coefficient
  layout ``n*n + n + m``.
* :mod:`.grid` -- the Gauss-Legendre x uniform grid of the northern hemisphere and the patch maps
  of eqs 32-34.
* :mod:`.transform` -- forward (eq. 22, with the ``1/4pi`` normalization of eq. 18) and inverse
  (eq. 13) transforms of mirror-symmetric functions, on the grid and at scattered points, and the
  difference synthesis of eq. 51.

:mod:`.grid` and :mod:`.transform` are the paper's transform of a function sampled on a grid
(eqs 13, 22, 28-31, 51): a tested, benchmarked implementation (``benchmarks/bench_transforms.py``)
that the scheme does NOT use. The scheme's analysis integrates u over the mesh's own faces
(:mod:`jaxmark.scheme.sampling`, :mod:`jaxmark.scheme.surface.quadrature`), because grid
sampling jumps when a grid point changes face; what it takes from this package is the
coordinates (:mod:`.coordinates`), the basis and its recursion and the coefficient layout
(:mod:`.legendre`).
* :mod:`.reference` -- slow numpy/scipy reference used by the tests (not re-exported).

Everything is float64 (importing :mod:`jaxmark` enables ``jax_enable_x64``), jitted and
differentiable.
"""

from .coordinates import cartesian_to_jacobi, du_direction, jacobi_to_cartesian
from .grid import HemisphereGrid, hemisphere_grid, patch_to_sphere, sphere_to_patch
from .legendre import (
    assoc_legendre,
    coef_index,
    degrees_orders,
    n_coefs,
    real_harmonics,
    symmetric_mask,
)
from .transform import (
    TransformPlan,
    basis_points,
    forward_grid,
    forward_grid_batch,
    forward_points,
    inverse_grid,
    inverse_grid_batch,
    make_plan,
    synthesize_difference,
    synthesize_points,
)

__all__ = [
    "HemisphereGrid",
    "TransformPlan",
    "assoc_legendre",
    "basis_points",
    "cartesian_to_jacobi",
    "coef_index",
    "degrees_orders",
    "du_direction",
    "forward_grid",
    "forward_grid_batch",
    "forward_points",
    "hemisphere_grid",
    "inverse_grid",
    "inverse_grid_batch",
    "jacobi_to_cartesian",
    "make_plan",
    "n_coefs",
    "patch_to_sphere",
    "real_harmonics",
    "sphere_to_patch",
    "symmetric_mask",
    "synthesize_difference",
    "synthesize_points",
]
