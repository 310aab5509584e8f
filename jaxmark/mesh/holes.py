"""Hole filling for analysis only (Section IV.A; the bunny has five holes in its base).

Each boundary loop is closed by a fan of triangles around one new vertex placed
at the mean of the loop's vertices. The filled mesh is used for smoothing and
geodesics; the new vertices never reach an output file. Because every added
vertex is the plain mean of its loop, the map from the real vertices to the
filled mesh is linear: ``filled_vertices = fill.lift @ vertices``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from jaxmark.mesh.geometry import boundary_loops


@dataclass(frozen=True)
class FilledMesh:
    """A hole-filled mesh and the linear map that builds it from the real vertices.

    Attributes:
        faces: (m + m_fill, 3) faces, the real ones first.
        n_real: number of real vertices n; vertices n.. are added fan centres.
        lift: sparse (n + n_fill, n) matrix, identity on the real vertices and the
            loop mean for each added one.
        n_real_faces: m.
    """

    faces: np.ndarray
    n_real: int
    lift: sp.csr_matrix
    n_real_faces: int

    @property
    def n_vertices(self) -> int:
        return self.lift.shape[0]


def fill_holes(n_vertices: int, faces: np.ndarray) -> FilledMesh:
    """Close every boundary loop by a fan around its mean (see module docstring)."""
    loops = boundary_loops(faces)
    rows, cols, vals = [np.arange(n_vertices)], [np.arange(n_vertices)], [np.ones(n_vertices)]
    new_faces = [faces]
    for k, loop in enumerate(loops):
        c = n_vertices + k
        rows.append(np.full(len(loop), c))
        cols.append(loop)
        vals.append(np.full(len(loop), 1.0 / len(loop)))
        # Boundary edges run (a -> b) in the existing faces; the fan uses (b -> a).
        a, b = loop, np.roll(loop, -1)
        new_faces.append(np.stack([b, a, np.full(len(loop), c)], axis=1))
    n_total = n_vertices + len(loops)
    lift = sp.coo_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
        shape=(n_total, n_vertices),
    ).tocsr()
    return FilledMesh(
        faces=np.concatenate(new_faces).astype(np.int64),
        n_real=n_vertices,
        lift=lift,
        n_real_faces=len(faces),
    )
