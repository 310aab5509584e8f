"""Linear smoothing with uniform ("umbrella") weights (connectivity unchanged).

One step is eq. 23 of the paper, ``x_j <- x_j + lambda sum_i w_ij (x_i - x_j)`` with
``w_ij = 1 / valence_j`` over the one-ring of ``x_j``, applied to all vertices at once.

* :func:`taubin_smoothing`: the paper's attacks E-G (Taubin, "A signal processing
  approach to fair surface design", SIGGRAPH 1995).
* :func:`laplacian_smoothing`: the LIRIS benchmark's Laplacian smoothing (Wang et al.,
  SMI 2010).
"""

from __future__ import annotations

import numpy as np

from jaxmark.mesh.smoothing import taubin_mu

from ._mesh import as_arrays, boundary_vertex_mask, umbrella_matrix

__all__ = ["laplacian_smoothing", "taubin_mu", "taubin_smoothing"]


def _smooth(v, f, factors, keep_boundary):
    w, valence = umbrella_matrix(f, len(v))
    frozen = valence == 0
    if keep_boundary:
        frozen |= boundary_vertex_mask(f, len(v))
    move = (~frozen)[:, None]
    v = v.copy()
    for factor in factors:
        v = v + factor * np.where(move, w @ v - v, 0.0)
    return v


def taubin_smoothing(
    vertices,
    faces,
    *,
    iterations: int,
    lambda_: float = 0.6,
    k_pb: float = 0.1,
    keep_boundary: bool = False,
    seed: int | None = None,
):
    """Taubin lambda|mu smoothing, ``iterations`` times (paper: 2, 5, 12).

    Each iteration is a shrinking step with ``lambda_`` then an inflating step with
    ``mu = 1 / (k_pb - 1 / lambda_)``. Paper (Section V): "Taubin smoothing attacks,
    with parameters lambda = 0.6 | k_PB = 0.1". The paper does not say how boundaries
    are treated: by default every vertex moves (boundary vertices average their one-ring
    too); ``keep_boundary=True`` freezes them. Unreferenced vertices never move.

    Parameters
    ----------
    vertices : (n, 3) float array; faces : (m, 3) int array (returned unchanged).
    iterations : number of lambda|mu pairs, >= 0.
    lambda_ : positive factor, 0 < lambda_ < 1.
    k_pb : pass-band frequency, 0 < k_pb < 1 / lambda_.
    keep_boundary : freeze vertices on open boundaries.
    seed : ignored (deterministic attack).

    Returns ``(vertices (n, 3), faces (m, 3))``.
    """
    v, f = as_arrays(vertices, faces)
    if iterations < 0:
        raise ValueError(f"iterations must be >= 0, got {iterations}")
    if not 0 < k_pb < 1.0 / lambda_:
        raise ValueError("need 0 < k_pb < 1 / lambda_")
    mu = taubin_mu(lambda_, k_pb)
    return _smooth(v, f, [lambda_, mu] * int(iterations), keep_boundary), f.copy()


def laplacian_smoothing(
    vertices,
    faces,
    *,
    iterations: int,
    lambda_: float = 0.1,
    keep_boundary: bool = True,
    seed: int | None = None,
):
    """LIRIS Laplacian smoothing: ``p <- p + lambda (mean of neighbours - p)``.

    The benchmark uses lambda = 0.1 with 5, 10, 30 and 50 iterations and keeps the
    boundary vertices fixed (``keep_boundary``). Unreferenced vertices never move.

    Parameters
    ----------
    vertices : (n, 3) float array; faces : (m, 3) int array (returned unchanged).
    iterations : number of steps, >= 0.
    lambda_ : step factor (benchmark: 0.1).
    keep_boundary : freeze vertices on open boundaries.
    seed : ignored (deterministic attack).

    Returns ``(vertices (n, 3), faces (m, 3))``.
    """
    v, f = as_arrays(vertices, faces)
    if iterations < 0:
        raise ValueError(f"iterations must be >= 0, got {iterations}")
    return _smooth(v, f, [lambda_] * int(iterations), keep_boundary), f.copy()
