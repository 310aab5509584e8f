"""Basic triangle-mesh geometry: face areas and normals, vertex normals and areas,
adjacency.

All functions take plain arrays: ``vertices`` float64 (n, 3), ``faces`` int64 (m, 3).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp


def face_normals_areas(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit face normals (m, 3) and face areas (m,). Degenerate faces get a zero normal."""
    v0, v1, v2 = (vertices[faces[:, k]] for k in range(3))
    cross = np.cross(v1 - v0, v2 - v0)
    dbl = np.linalg.norm(cross, axis=1)
    normals = np.divide(cross, dbl[:, None], out=np.zeros_like(cross), where=dbl[:, None] > 0)
    return normals, 0.5 * dbl


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Unit area-weighted vertex normals (n, 3): the normalized sum of the incident
    faces' area vectors (zero at unreferenced vertices)."""
    v0, v1, v2 = (vertices[faces[:, k]] for k in range(3))
    cross = np.cross(v1 - v0, v2 - v0)
    acc = np.zeros_like(vertices, dtype=np.float64)
    for k in range(3):
        np.add.at(acc, faces[:, k], cross)
    norm = np.linalg.norm(acc, axis=1, keepdims=True)
    return np.divide(acc, norm, out=np.zeros_like(acc), where=norm > 0)


def face_areas(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Face areas (m,)."""
    return face_normals_areas(vertices, faces)[1]


def vertex_areas(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Barycentric vertex areas (n,): a third of the area of every incident face."""
    a = face_areas(vertices, faces) / 3.0
    out = np.zeros(len(vertices))
    for k in range(3):
        np.add.at(out, faces[:, k], a)
    return out


def adjacency(n_vertices: int, faces: np.ndarray) -> sp.csr_matrix:
    """Symmetric 0/1 vertex adjacency matrix (n, n) of the mesh's edges.

    The one adjacency of the package (the smoothers, the attacks, the components).
    A face with a repeated vertex adds no self-loop: a vertex is not its own
    neighbour, so such faces count only for their distinct edges.
    """
    i = np.concatenate([faces[:, 0], faces[:, 1], faces[:, 2]])
    j = np.concatenate([faces[:, 1], faces[:, 2], faces[:, 0]])
    distinct = i != j
    i, j = i[distinct], j[distinct]
    a = sp.coo_matrix((np.ones(len(i)), (i, j)), shape=(n_vertices, n_vertices)).tocsr()
    a = a + a.T
    a.data[:] = 1.0
    return a.tocsr()


def connected_components(n_vertices: int, faces: np.ndarray) -> np.ndarray:
    """Component label (n,) of every vertex; unreferenced vertices get their own labels."""
    n_comp, labels = sp.csgraph.connected_components(adjacency(n_vertices, faces), directed=False)
    return labels


def sorted_member(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``np.isin(a, b)`` for integer arrays, by sorting ``b`` and a binary search.

    numpy 2.4's ``isin`` (and ``unique`` without ``return_inverse``) hashes integers
    whose range is large, such as the edge keys ``i * 2^32 + j``, slowly: 0.4-0.9 s for
    the 600k keys of a 100k-vertex mesh against 20-44 ms here
    (``benchmarks/results/scaling/README.md``).
    """
    a, b = np.asarray(a), np.sort(np.asarray(b).ravel())
    if len(b) == 0:
        return np.zeros(a.shape, dtype=bool)
    i = np.minimum(np.searchsorted(b, a), len(b) - 1)
    return b[i] == a


def boundary_loops(faces: np.ndarray) -> list[np.ndarray]:
    """Ordered boundary loops of a manifold triangle mesh (list of vertex-index arrays).

    An edge is on the boundary when exactly one face uses it; loops follow the
    faces' orientation.
    """
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    key_fwd = e[:, 0].astype(np.int64) * (1 << 32) + e[:, 1]
    key_rev = e[:, 1].astype(np.int64) * (1 << 32) + e[:, 0]
    boundary = ~sorted_member(key_fwd, key_rev)
    be = e[boundary]
    if len(be) == 0:
        return []
    nxt: dict[int, int] = {}
    for a, b in be:
        nxt[int(a)] = int(b)
    loops = []
    seen: set[int] = set()
    for start in be[:, 0]:
        start = int(start)
        if start in seen:
            continue
        loop = [start]
        seen.add(start)
        cur = nxt.get(start)
        while cur is not None and cur != start and cur not in seen:
            loop.append(cur)
            seen.add(cur)
            cur = nxt.get(cur)
        if cur == start and len(loop) >= 3:
            loops.append(np.array(loop, dtype=np.int64))
    return loops
