"""Element reordering (LIRIS benchmark, Wang et al., SMI 2010): the same surface, listed
in another order."""

from __future__ import annotations

import numpy as np

from ._mesh import as_arrays

__all__ = ["reordering"]


def reordering(vertices, faces, *, shift_corners: bool = True, seed: int):
    """Permute the vertices and the faces at random and remap the face indices.

    Output vertex ``i`` is input vertex ``p[i]`` for a random permutation ``p``; output
    face ``j`` is input face ``q[j]`` for another, with its indices remapped. With
    ``shift_corners`` each face's corners are also rotated cyclically by a random
    0, 1 or 2 places, which keeps its orientation. The surface (the set of triangles
    as coordinate triples) is unchanged.

    Parameters
    ----------
    vertices : (n, 3) float array; faces : (m, 3) int array.
    shift_corners : also rotate the corner order within each face.
    seed : seed of ``numpy.random.default_rng``.

    Returns ``(vertices (n, 3), faces (m, 3))``.
    """
    v, f = as_arrays(vertices, faces)
    rng = np.random.default_rng(seed)
    p = rng.permutation(len(v))
    q = rng.permutation(len(f))
    shift = rng.integers(0, 3, len(f))
    new_index = np.empty(len(v), dtype=np.int64)
    new_index[p] = np.arange(len(v))
    g = new_index[f[q]]
    if shift_corners:
        cols = (np.arange(3)[None, :] + shift[:, None]) % 3
        g = np.take_along_axis(g, cols, axis=1)
    return v[p].copy(), np.ascontiguousarray(g)
