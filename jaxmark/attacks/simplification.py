"""Mesh simplification by edge collapse, to a target number of vertices, edges or faces.

* Paper attacks H and I (Konstantinides et al. 2009, Section V): "0.2 mesh
  simplification corresponds to the removal of 20% of the vertices": ``count="vertices"``.
* LIRIS benchmark (Wang et al., SMI 2010): simplification removing 10, 30, 50, 70, 90,
  95 and 97.5 % of the edges: ``count="edges"``. The benchmark uses CGAL's
  Lindstrom-Turk edge collapse; here it is Garland-Heckbert quadric decimation
  (``fast_simplification``, the default) or libigl's ``qslim``, so the resulting
  geometry differs from the benchmark's at the same count.

Both decimators take a *face* target. Each interior edge collapse removes one vertex,
three edges and two faces (a boundary collapse: one vertex, two edges, one face), so the
first face target is ``F - 2 (V - V_goal)`` for vertices and ``F - (2 / 3) (E - E_goal)``
for edges (on a closed mesh 2 E = 3 F, so removing a fraction r of the edges removes
about r of the faces and r of the vertices). The count reached is then measured on the
repaired output (:func:`~jaxmark.attacks._mesh.clean_mesh`) and the face target corrected
by secant steps, at most ``max_rounds`` decimations in all, keeping the closest result.
On the test meshes (closed and open, 1-2.6 k vertices, and the bunny) the count lands
within max(2, 1 %) of the goal; on a closed mesh the edge count is a multiple of 3, so
an edge goal can be missed by one or two. The decimators can stall short of very small
targets; the closest result is returned, not an error.
"""

from __future__ import annotations

import numpy as np

from ._mesh import as_arrays, clean_mesh, unique_edges

__all__ = ["element_count", "simplification"]

_METHODS = ("fast_simplification", "qslim")
_COUNTS = ("vertices", "edges", "faces")
# Faces removed per element removed, for an interior edge collapse.
_FACES_PER_ELEMENT = {"vertices": 2.0, "edges": 2.0 / 3.0, "faces": 1.0}


def element_count(vertices: np.ndarray, faces: np.ndarray, count: str) -> int:
    """Number of referenced vertices, of unique undirected edges, or of faces."""
    if count == "vertices":
        return int(np.unique(faces).size)
    if count == "edges":
        return len(unique_edges(faces)[0])
    if count == "faces":
        return len(faces)
    raise ValueError(f"count must be one of {_COUNTS}, got {count!r}")


def _decimate(v, f, target_faces, method, agg):
    target_faces = int(max(1, min(len(f), round(target_faces))))
    if method == "fast_simplification":
        import fast_simplification

        u, g = fast_simplification.simplify(v, f, target_count=target_faces, agg=agg)
    else:
        import igl

        u, g, _, _ = igl.qslim(
            np.asfortranarray(v), np.asfortranarray(f.astype(np.int32)), target_faces
        )
    return clean_mesh(np.asarray(u, dtype=np.float64), np.asarray(g, dtype=np.int64))


def simplification(
    vertices,
    faces,
    *,
    reduction: float,
    count: str = "vertices",
    method: str = "fast_simplification",
    agg: float = 7.0,
    max_rounds: int = 5,
    seed: int | None = None,
):
    """Remove the fraction ``reduction`` of the vertices (or edges, or faces) by decimation.

    Parameters
    ----------
    vertices : (n, 3) float array; faces : (m, 3) int array, an edge-manifold mesh.
    reduction : fraction removed, in [0, 1) (paper H/I: 0.2, 0.6 of the vertices; LIRIS:
        0.1, 0.3, 0.5, 0.7, 0.9, 0.95, 0.975 of the edges).
    count : "vertices" (paper), "edges" (LIRIS) or "faces".
    method : "fast_simplification" (quadric decimation, Garland-Heckbert with
        fast-simplification's aggressiveness ``agg``) or "qslim" (``igl.qslim``:
        slower, lower Hausdorff error).
    agg : fast-simplification's aggressiveness (its default 7); unused by qslim.
    max_rounds : decimations allowed to home in on the count (>= 1).
    seed : ignored (deterministic attack).

    Returns ``(vertices (k, 3), faces (m', 3))``, repaired so that every edge has at most
    two faces, with no duplicate or degenerate faces and no unreferenced vertices. The
    vertex order is the decimator's, not the input's.
    """
    v, f = as_arrays(vertices, faces)
    if method not in _METHODS:
        raise ValueError(f"method must be one of {_METHODS}, got {method!r}")
    if not 0 <= reduction < 1:
        raise ValueError(f"reduction must lie in [0, 1), got {reduction}")
    v, f = clean_mesh(v, f)
    start = element_count(v, f, count)
    goal = round((1.0 - reduction) * start)
    if reduction == 0 or goal >= start:
        return v, f
    slope = _FACES_PER_ELEMENT[count]
    target = len(f) - slope * (start - goal)
    best = None
    tried = {}
    for _ in range(max(1, int(max_rounds))):
        key = int(max(1, min(len(f), round(target))))
        if key in tried:
            break
        u, g = _decimate(v, f, key, method, agg)
        reached = element_count(u, g, count)
        tried[key] = reached
        if best is None or abs(reached - goal) < abs(best[2] - goal):
            best = (u, g, reached)
        if reached == goal:
            break
        # Secant step on (face target -> count reached); fall back to the nominal slope.
        pts = sorted(tried.items(), key=lambda kv: abs(kv[1] - goal))[:2]
        if len(pts) == 2 and pts[0][1] != pts[1][1]:
            local = (pts[0][0] - pts[1][0]) / (pts[0][1] - pts[1][1])
            if local > 0:
                slope = local
        target = key + slope * (goal - reached)
    return best[0], best[1]
