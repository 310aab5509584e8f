"""The surface a mesh's faces describe, whatever the file's vertex bookkeeping: corners
at one position welded, the winding made consistent.

An STL file is a triangle soup (three corners a face, no shared vertices), and many
GLB and OBJ exports split vertices along UV seams and normal creases. Read as they are,
such meshes have no connectivity, or open boundaries along every seam: the analysis
found "3 vertices in the largest component" for an STL, and a watermark that moved the
two copies of a seam vertex apart would crack the surface. Faces whose winding
disagrees with their neighbours' cancel in the patch window's vector area and turn the
enclosed volume's moments into noise (half the faces of a torus flipped: no patch, or a
NaN scale). :func:`analysis_faces` gives the faces the scheme analyses instead, and the
representative each vertex follows, so that every copy of a corner moves as one.

A mesh with no coincident referenced vertices and a consistent winding (every directed
edge used at most once) gets its own face array back, unchanged: its analysis is the
same bit for bit.
"""

from __future__ import annotations

import numpy as np

__all__ = ["analysis_faces"]


def _representatives(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(n,): for each vertex, the lowest-indexed referenced vertex at exactly its
    position (itself when none; unreferenced vertices always keep themselves)."""
    n = len(vertices)
    rep = np.arange(n)
    ref = np.flatnonzero(np.bincount(faces.ravel(), minlength=n))  # sorted, unique
    # Only vertices whose x occurs twice can coincide: the full row sort (10x slower
    # than one key's) runs on those alone.
    x0 = vertices[ref, 0]
    o = np.argsort(x0, kind="stable")
    eq = x0[o][1:] == x0[o][:-1]
    if not eq.any():
        return rep
    mark = np.zeros(len(o), dtype=bool)
    mark[1:] |= eq
    mark[:-1] |= eq
    ref = ref[np.sort(o[mark])]
    x = vertices[ref]
    order = np.lexsort((x[:, 2], x[:, 1], x[:, 0]))
    xs = x[order]
    same = np.all(xs[1:] == xs[:-1], axis=1)
    if not same.any():
        return rep
    # Runs of equal rows in sorted order; the run's smallest original index leads it.
    start = np.concatenate([[True], ~same])
    run = np.cumsum(start) - 1
    lead = np.full(run[-1] + 1, n, dtype=np.int64)
    np.minimum.at(lead, run, ref[order])
    rep[ref[order]] = lead[run]
    return rep


def _consistent(faces: np.ndarray, n: int) -> bool:
    """Whether no directed edge is used twice (a consistent winding on a manifold)."""
    e = faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    code = np.sort(e[:, 0] * np.int64(n) + e[:, 1])
    return not bool(np.any(code[1:] == code[:-1]))


def _orient(faces: np.ndarray) -> np.ndarray:
    """The faces consistently wound within each orientable connected patch (libigl's
    breadth-first orientation), each patch keeping the winding of the larger share of
    its input faces (a consistent mesh would keep all of them)."""
    import igl

    oriented, comp = igl.bfs_orient(np.ascontiguousarray(faces, dtype=np.int64))
    oriented = np.asarray(oriented, dtype=np.int64)
    # A face kept its winding when its first corner is followed by the same one.
    pos = np.argmax(faces == oriented[:, :1], axis=1)
    kept = faces[np.arange(len(faces)), (pos + 1) % 3] == oriented[:, 1]
    comp = np.asarray(comp, dtype=np.int64)
    n_comp = int(comp.max()) + 1 if len(comp) else 0
    votes = np.bincount(comp, weights=np.where(kept, 1.0, -1.0), minlength=n_comp)
    flip = votes[comp] < 0
    oriented[flip] = oriented[flip][:, ::-1]
    return oriented


def analysis_faces(vertices, faces) -> tuple[np.ndarray, np.ndarray]:
    """(faces (m', 3) int64, representative (n,) int64): the faces with every corner
    replaced by the lowest-indexed referenced vertex at exactly its position, the faces
    that collapse (two corners welded) dropped, and the winding made consistent where it
    is not (:func:`_orient`). ``vertices[representative]`` is the same array; moving
    each vertex with its representative keeps the copies of a corner together. When
    nothing needs welding or orienting, ``faces`` itself comes back."""
    vertices = np.asarray(vertices, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64)
    rep = _representatives(vertices, faces)
    out = faces
    if np.any(rep != np.arange(len(rep))):
        out = rep[faces]
        keep = (out[:, 0] != out[:, 1]) & (out[:, 1] != out[:, 2]) & (out[:, 0] != out[:, 2])
        out = out[keep]
    if len(out) and not _consistent(out, len(vertices)):
        out = _orient(out)
    return out, rep
