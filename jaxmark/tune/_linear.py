"""Fixed linear operators as JAX functions that differentiate in both modes.

* :func:`bcoo` turns a scipy sparse matrix into a ``jax.experimental.sparse.BCOO``
  (matrix-vector products transpose natively, so ``grad`` and ``jvp`` both work);
* :class:`PrefactoredSolve` solves ``A X = B`` for a fixed sparse symmetric A with a
  scipy LU factorization made once, wrapped in ``jax.lax.custom_linear_solve``
  (the solve itself runs as a ``pure_callback``; its derivative is another solve
  with the same factors, in forward and in reverse mode).

Pass these objects to jitted functions as ARGUMENTS (they are pytrees), not as
closed-over constants: XLA otherwise constant-folds their index arrays, which
is slow on large meshes (``docs/measurements.md``).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from jax.experimental import sparse as jsparse


def bcoo(matrix) -> jsparse.BCOO:
    """A scipy sparse matrix as a float64 BCOO (duplicates summed, zeros dropped)."""
    m = sp.coo_matrix(matrix)
    m.sum_duplicates()
    m.eliminate_zeros()
    return jsparse.BCOO.from_scipy_sparse(m.astype(np.float64))


@jax.tree_util.register_pytree_node_class
class PrefactoredSolve:
    """X = A^{-1} B for a fixed symmetric sparse A (n, n); B is (n,) or (n, k).

    ``A`` is kept as a BCOO (for the matrix-vector product that
    ``custom_linear_solve`` differentiates through) and as a scipy LU factorization
    (for the solve, run on the host).
    """

    def __init__(self, matrix, _lu=None, _bcoo=None):
        if _lu is None:
            a = sp.csc_matrix(matrix, dtype=np.float64)
            if abs(a - a.T).max() > 1e-12 * abs(a).max():
                raise ValueError("PrefactoredSolve needs a symmetric matrix")
            _lu = spla.splu(a)
            _bcoo = bcoo(a)
        self._lu = _lu
        self.matrix = _bcoo

    def tree_flatten(self):
        return (self.matrix,), self._lu

    @classmethod
    def tree_unflatten(cls, lu, children):
        return cls(None, _lu=lu, _bcoo=children[0])

    def _host_solve(self, b):
        b = np.asarray(b, dtype=np.float64)
        return self._lu.solve(b).astype(np.float64)

    def __call__(self, b):
        b = jnp.asarray(b, dtype=jnp.float64)
        matrix = self.matrix

        def matvec(x):
            return matrix @ x

        def solve(_, rhs):
            return jax.pure_callback(
                self._host_solve,
                jax.ShapeDtypeStruct(rhs.shape, rhs.dtype),
                rhs,
                vmap_method="sequential",
            )

        return jax.lax.custom_linear_solve(matvec, b, solve, symmetric=True)
