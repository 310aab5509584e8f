"""Array helpers shared by the attacks: validation, connectivity, repair.

Every helper works on plain arrays: ``vertices`` is an ``(n, 3)`` float64 array and
``faces`` an ``(m, 3)`` int64 array of indices into it. Edges are numbered by
:func:`unique_edges`; the face-edge ``(f, k)`` joins corners ``k`` and ``k + 1 (mod 3)``
of face ``f`` and is stored at position ``3 f + k`` of the flattened face-edge list.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from jaxmark.mesh.geometry import adjacency

__all__ = [
    "as_arrays",
    "boundary_vertex_mask",
    "clean_mesh",
    "face_areas",
    "face_edges",
    "remove_unreferenced",
    "surface_centroid",
    "umbrella_matrix",
    "unique_edges",
    "vertex_valence",
]


def as_arrays(vertices, faces) -> tuple[np.ndarray, np.ndarray]:
    """Validate a triangle mesh and return C-contiguous ``(float64 (n, 3), int64 (m, 3))``.

    Raises ``ValueError`` on wrong shapes or out-of-range indices, ``TypeError`` on
    non-integer faces. The inputs are never modified (the outputs may share memory with
    them when no conversion is needed, so callers copy before writing).
    """
    v = np.ascontiguousarray(np.asarray(vertices, dtype=np.float64))
    if v.ndim != 2 or v.shape[1] != 3:
        raise ValueError(f"vertices must have shape (n, 3), got {v.shape}")
    f = np.asarray(faces)
    if f.size == 0:
        f = np.zeros((0, 3), dtype=np.int64)
    if f.ndim != 2 or f.shape[1] != 3:
        raise ValueError(f"faces must have shape (m, 3), got {f.shape}")
    if not np.issubdtype(f.dtype, np.integer):
        raise TypeError(f"faces must hold integers, got {f.dtype}")
    f = np.ascontiguousarray(f, dtype=np.int64)
    if f.size and (f.min() < 0 or f.max() >= len(v)):
        raise ValueError(f"face indices must lie in [0, {len(v)}), got [{f.min()}, {f.max()}]")
    return v, f


def face_edges(faces: np.ndarray) -> np.ndarray:
    """Directed face-edges ``(3 m, 2)``: row ``3 f + k`` is ``(F[f, k], F[f, (k + 1) % 3])``."""
    return np.stack([faces, np.roll(faces, -1, axis=1)], axis=2).reshape(-1, 2)


def unique_edges(faces: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Undirected edges of a triangle mesh.

    Returns ``(edges (e, 2) sorted per row, inverse (3 m,), counts (e,))`` where
    ``edges[inverse[3 f + k]]`` is face-edge ``(f, k)`` and ``counts`` the number of
    faces on each edge (1: boundary, 2: interior manifold, > 2: non-manifold).
    """
    if len(faces) == 0:
        return np.zeros((0, 2), np.int64), np.zeros(0, np.int64), np.zeros(0, np.int64)
    he = np.sort(face_edges(faces), axis=1)
    edges, inverse, counts = np.unique(he, axis=0, return_inverse=True, return_counts=True)
    return edges, inverse.reshape(-1), counts


def face_areas(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Triangle areas ``(m,)``."""
    t = vertices[faces]
    return 0.5 * np.linalg.norm(np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]), axis=1)


def surface_centroid(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Centre of mass of the surface ``(3,)``: face barycentres weighted by area.

    This is the centre of mass of the paper's Section IV-A ("a common mistake ... is to
    use the points of the 3D mesh, instead of the area of its faces"). Falls back to the
    vertex mean when the surface has no area.
    """
    a = face_areas(vertices, faces)
    total = a.sum()
    if not total > 0:
        return vertices.mean(axis=0)
    return (a[:, None] * vertices[faces].mean(axis=1)).sum(axis=0) / total


def boundary_vertex_mask(faces: np.ndarray, n_vertices: int) -> np.ndarray:
    """``(n,)`` bool: vertices on an edge that belongs to exactly one face."""
    edges, _, counts = unique_edges(faces)
    mask = np.zeros(n_vertices, dtype=bool)
    mask[edges[counts == 1].ravel()] = True
    return mask


def vertex_valence(faces: np.ndarray, n_vertices: int) -> np.ndarray:
    """``(n,)`` int: number of distinct neighbours of each vertex (0 if unreferenced)."""
    return np.asarray(adjacency(n_vertices, faces).sum(axis=1)).ravel().astype(np.int64)


def umbrella_matrix(faces: np.ndarray, n_vertices: int) -> tuple[sp.csr_matrix, np.ndarray]:
    """Uniform ("umbrella") averaging operator.

    Returns ``(W (n, n) sparse, valence (n,))`` with ``(W @ V)[i]`` the mean of the
    one-ring neighbours of vertex ``i`` (weights ``w_ij = 1 / valence_i``, eq. 23 of the
    paper with uniform weights); rows of unreferenced vertices are zero, so callers must
    mask them (``valence == 0``). The umbrella Laplacian is ``W @ V - V``.
    """
    a = adjacency(n_vertices, faces)
    valence = np.asarray(a.sum(axis=1)).ravel()
    inv = np.divide(1.0, valence, out=np.zeros_like(valence), where=valence > 0)
    return sp.diags(inv) @ a, valence.astype(np.int64)


def remove_unreferenced(
    vertices: np.ndarray, faces: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Drop vertices no face uses; keep the order of the others.

    Returns ``(vertices (k, 3), faces (m, 3) remapped, kept (k,))`` with
    ``vertices_out = vertices[kept]``.
    """
    used = np.zeros(len(vertices), dtype=bool)
    used[faces.ravel()] = True
    kept = np.flatnonzero(used)
    remap = np.full(len(vertices), -1, dtype=np.int64)
    remap[kept] = np.arange(len(kept))
    return vertices[kept], remap[faces], kept


def clean_mesh(vertices, faces) -> tuple[np.ndarray, np.ndarray]:
    """Repair what decimators emit, so that the result is a valid triangle mesh.

    In order: (1) drop combinatorially degenerate faces (a repeated index); (2) drop
    duplicate faces (same three vertices in any order; the first is kept); (3) make
    every edge edge-manifold: while some edge has more than two faces, remove, for each
    such edge, its incident face of smallest area (ties: the larger index), which removes
    fins and folded-over sheets and leaves at most two faces per edge; (4) drop
    unreferenced vertices and remap.

    Non-manifold *vertices* (two fans meeting at a vertex) are valid for every attack
    and metric here and are left as they are.

    Returns ``(vertices (k, 3) float64, faces (m', 3) int64)``.
    """
    v, f = as_arrays(vertices, faces)
    f = f[(f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 2] != f[:, 0])]
    if len(f):
        _, first = np.unique(np.sort(f, axis=1), axis=0, return_index=True)
        f = f[np.sort(first)]
    while len(f):
        _, inverse, counts = unique_edges(f)
        bad_entries = np.flatnonzero(counts[inverse] > 2)
        if len(bad_entries) == 0:
            break
        area = face_areas(v, f)
        fi = bad_entries // 3
        ei = inverse[bad_entries]
        order = np.lexsort((-fi, area[fi], ei))
        ei_sorted = ei[order]
        first_of_edge = np.r_[True, ei_sorted[1:] != ei_sorted[:-1]]
        drop = np.zeros(len(f), dtype=bool)
        drop[fi[order][first_of_edge]] = True
        f = f[~drop]
    v, f, _ = remove_unreferenced(v, f)
    return v, f
