"""Cropping: cut away a given share of the surface with a random plane (LIRIS
benchmark, Wang et al., SMI 2010: 10, 30 and 50 %)."""

from __future__ import annotations

import numpy as np

from ._mesh import as_arrays, face_areas, remove_unreferenced

__all__ = ["cropping"]


def cropping(vertices, faces, *, fraction: float, seed: int):
    """Remove the faces on one side of a random plane, about ``fraction`` of the area.

    The plane's normal ``u`` is uniform on the unit sphere (the normalised first draw
    ``default_rng(seed).standard_normal(3)``); a face is removed
    when its centroid ``c`` has ``u . c > t``. The offset ``t`` is chosen so that the
    removed area is as close as possible to ``fraction`` of the total: the faces are
    sorted by ``u . c`` and the cut placed at the prefix whose cumulative area is nearest
    the target (the exact optimum of the bisection on ``t`` that the step function
    allows). The share removed therefore differs from ``fraction`` by at most half the
    area of one face at the cut. Vertices no longer used are dropped and the faces
    remapped; the remaining vertices keep their order.

    The benchmark distributes its own cropped models; its cut is not reproduced here,
    only its three ratios.

    Parameters
    ----------
    vertices : (n, 3) float array; faces : (m, 3) int array.
    fraction : share of the surface area to remove, in [0, 1).
    seed : seed of ``numpy.random.default_rng``.

    Returns ``(vertices (k, 3), faces (m', 3))``.
    """
    v, f = as_arrays(vertices, faces)
    if not 0 <= fraction < 1:
        raise ValueError(f"fraction must lie in [0, 1), got {fraction}")
    rng = np.random.default_rng(seed)
    u = rng.standard_normal(3)
    u /= np.linalg.norm(u)
    if len(f) == 0:
        return v.copy(), f.copy()
    area = face_areas(v, f)
    height = v[f].mean(axis=1) @ u
    order = np.argsort(-height, kind="stable")
    cum = np.concatenate([[0.0], np.cumsum(area[order])]) / area.sum()
    k = int(np.argmin(np.abs(cum - fraction)))
    keep = np.ones(len(f), dtype=bool)
    keep[order[:k]] = False
    v_out, f_out, _ = remove_unreferenced(v, f[keep])
    return v_out, f_out
