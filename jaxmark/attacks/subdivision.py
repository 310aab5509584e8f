"""Subdivision (one iteration each in the LIRIS benchmark, Wang et al., SMI 2010).

* :func:`loop_subdivision`: Loop's scheme (``igl.loop``): V -> V + E, F -> 4 F, the old
  vertices move by Loop's masks.
* :func:`midpoint_subdivision`: 1-to-4 split at edge midpoints (``igl.upsample``): the
  geometry is unchanged, V -> V + E, F -> 4 F.
* :func:`sqrt3_subdivision`: Kobbelt's sqrt(3) scheme ("sqrt(3)-subdivision", SIGGRAPH
  2000), written here: V -> V + F, F -> 3 F.

The output's first ``n`` vertices are the input's (moved, for Loop and sqrt3).
"""

from __future__ import annotations

import numpy as np

from ._mesh import as_arrays, boundary_vertex_mask, umbrella_matrix, unique_edges

__all__ = ["loop_subdivision", "midpoint_subdivision", "sqrt3_subdivision"]


def _check_iterations(iterations):
    if int(iterations) < 0:
        raise ValueError(f"iterations must be >= 0, got {iterations}")
    return int(iterations)


def loop_subdivision(vertices, faces, *, iterations: int = 1, seed: int | None = None):
    """Loop subdivision, ``iterations`` times (benchmark: 1), by ``igl.loop``.

    Parameters
    ----------
    vertices : (n, 3) float array; faces : (m, 3) int array, edge-manifold.
    iterations : number of subdivision steps, >= 0.
    seed : ignored (deterministic attack).

    Returns ``(vertices (n + e, 3), faces (4 m, 3))`` for one iteration (e edges).
    """
    import igl

    return _igl_subdivision(igl.loop, vertices, faces, iterations)


def midpoint_subdivision(vertices, faces, *, iterations: int = 1, seed: int | None = None):
    """Midpoint (1-to-4, "upsample") subdivision, ``iterations`` times, by ``igl.upsample``.

    Parameters
    ----------
    vertices : (n, 3) float array; faces : (m, 3) int array.
    iterations : number of subdivision steps, >= 0.
    seed : ignored (deterministic attack).

    Returns ``(vertices (n + e, 3), faces (4 m, 3))`` for one iteration (e edges).
    """
    import igl

    return _igl_subdivision(igl.upsample, vertices, faces, iterations)


def _igl_subdivision(igl_fn, vertices, faces, iterations):
    """Run a libigl subdivision ``igl_fn(V, F, k)`` with the attacks' input checks."""
    v, f = as_arrays(vertices, faces)
    k = _check_iterations(iterations)
    if k == 0 or len(f) == 0:
        return v.copy(), f.copy()
    # libigl reads out of bounds on unreferenced vertices (a segfault in most runs,
    # NaN vertices in the others; the bunny has 1,113 of them): subdivide the
    # referenced vertices only and keep the others where they are. libigl keeps
    # the original vertices first, so the result keeps the file's n vertices first
    # and appends the new ones.
    used = np.zeros(len(v), dtype=bool)
    used[f.ravel()] = True
    ref = np.flatnonzero(used)
    compact = np.full(len(v), -1, dtype=np.int64)
    compact[ref] = np.arange(len(ref))
    uc, gc = igl_fn(np.ascontiguousarray(v[ref]), compact[f], k)
    uc = np.array(uc, dtype=np.float64)
    gc = np.asarray(gc, dtype=np.int64)
    n_new = len(uc) - len(ref)
    u = np.concatenate([v, uc[len(ref) :]])
    u[ref] = uc[: len(ref)]
    back = np.concatenate([ref, len(v) + np.arange(n_new)])
    return u, back[gc]


def _sqrt3_once(v, f):
    n, m = len(v), len(f)
    _, inverse, counts = unique_edges(f)
    he = np.stack([f, np.roll(f, -1, axis=1)], axis=2).reshape(-1, 2)  # (3m, 2)
    face_of = np.repeat(np.arange(m), 3)
    centre = n + face_of  # index of the inserted centroid of each face-edge's face
    interior = counts[inverse] == 2

    # Edges on one face (boundary) or on more than two (non-manifold) keep their
    # triangle (a, b, centroid): no flip.
    keep = ~interior
    tris = [np.stack([he[keep, 0], he[keep, 1], centre[keep]], axis=1)]

    # Interior edges: pair the two face-edges and flip the old edge (a, b) into the
    # edge joining the two centroids.
    idx = np.flatnonzero(interior)
    idx = idx[np.argsort(inverse[idx], kind="stable")]
    first, second = idx[0::2], idx[1::2]
    a, b = he[first, 0], he[first, 1]
    mf, mg = centre[first], centre[second]
    tris.append(np.stack([a, mg, mf], axis=1))
    tris.append(np.stack([b, mf, mg], axis=1))
    new_f = np.concatenate(tris, axis=0)

    # Relax the old vertices: p <- (1 - alpha_n) p + alpha_n mean(neighbours), with
    # alpha_n = (4 - 2 cos(2 pi / n)) / 9; vertices on boundary or non-manifold edges
    # stay where they are.
    w, valence = umbrella_matrix(f, n)
    alpha = (4.0 - 2.0 * np.cos(2.0 * np.pi / np.maximum(valence, 1))) / 9.0
    frozen = (valence == 0) | boundary_vertex_mask(f, n)
    frozen[he[~interior].ravel()] = True
    alpha[frozen] = 0.0
    old = (1.0 - alpha[:, None]) * v + alpha[:, None] * (w @ v)
    new_v = np.concatenate([old, v[f].mean(axis=1)], axis=0)
    return new_v, new_f


def sqrt3_subdivision(vertices, faces, *, iterations: int = 1, seed: int | None = None):
    """Kobbelt's sqrt(3) subdivision, ``iterations`` times (benchmark: 1).

    One step: insert the centroid of every face, join it to the face's corners (1-to-3
    split), flip every old interior edge so that it joins the centroids of its two
    faces, and relax each old vertex of valence ``n`` towards the mean of its old
    one-ring, ``p <- (1 - a_n) p + a_n mean(p_i)`` with ``a_n = (4 - 2 cos(2 pi / n)) /
    9``. Face orientation is kept.

    Boundaries are handled simply, not by Kobbelt's rule (which trisects boundary edges
    every second step): an old edge on one face (or on more than two faces) is not
    flipped, its triangle ``(a, b, centroid)`` is kept, and the vertices of such edges
    are not relaxed. So every step gives exactly V -> V + F and F -> 3 F.

    Parameters
    ----------
    vertices : (n, 3) float array; faces : (m, 3) int array, consistently oriented.
    iterations : number of subdivision steps, >= 0.
    seed : ignored (deterministic attack).

    Returns ``(vertices (n + m, 3), faces (3 m, 3))`` for one iteration; vertex ``n + f``
    is the centroid of input face ``f``.
    """
    v, f = as_arrays(vertices, faces)
    v, f = v.copy(), f.copy()
    for _ in range(_check_iterations(iterations)):
        if len(f) == 0:
            break
        v, f = _sqrt3_once(v, f)
    return v, f
