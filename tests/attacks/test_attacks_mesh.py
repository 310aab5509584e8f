"""Validation and repair helpers (jaxmark.attacks._mesh)."""

import numpy as np
import pytest

from jaxmark.attacks._mesh import (
    as_arrays,
    boundary_vertex_mask,
    clean_mesh,
    surface_centroid,
    umbrella_matrix,
    unique_edges,
)


def test_as_arrays_validates():
    v = np.zeros((3, 3))
    with pytest.raises(ValueError):
        as_arrays(np.zeros((3, 2)), [[0, 1, 2]])
    with pytest.raises(ValueError):
        as_arrays(v, [[0, 1, 3]])
    with pytest.raises(TypeError):
        as_arrays(v, [[0.0, 1.0, 2.0]])
    vv, ff = as_arrays(v.tolist(), np.array([[0, 1, 2]], dtype=np.int32))
    assert vv.dtype == np.float64 and ff.dtype == np.int64


def test_clean_mesh_repairs_fins_duplicates_and_degenerates(valid_mesh):
    # Two triangles sharing edge (0, 1), a third "fin" on the same edge, a duplicate of
    # the first (reversed), a degenerate face and an unreferenced vertex (5).
    v = np.array([[0, 0, 0], [1, 0, 0], [0.5, 1, 0], [0.5, -1, 0], [0.5, 0, 0.1], [9, 9, 9]], float)
    f = np.array([[0, 1, 2], [1, 0, 3], [0, 1, 4], [2, 1, 0], [0, 0, 3]])
    u, g = clean_mesh(v, f)
    valid_mesh(u, g, manifold=True, no_unreferenced=True)
    # The fin (0, 1, 4) has the smallest area of the three faces on edge (0, 1).
    kept = {tuple(sorted(map(tuple, u[t].round(6).tolist()))) for t in g}
    assert kept == {
        tuple(sorted([(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.5, 1.0, 0.0)])),
        tuple(sorted([(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.5, -1.0, 0.0)])),
    }


def test_clean_mesh_keeps_a_valid_mesh(bumpy_sphere):
    v, f = bumpy_sphere
    u, g = clean_mesh(v, f)
    np.testing.assert_array_equal(u, v)
    np.testing.assert_array_equal(g, f)


def test_edges_boundary_and_umbrella(open_cap, bumpy_sphere):
    v, f = bumpy_sphere
    edges, inverse, counts = unique_edges(f)
    assert len(edges) == 3 * len(f) // 2 and (counts == 2).all()
    assert not boundary_vertex_mask(f, len(v)).any()
    w, valence = umbrella_matrix(f, len(v))
    np.testing.assert_allclose(np.asarray(w.sum(axis=1)).ravel(), 1.0)
    assert valence.sum() == 2 * len(edges)
    vo, fo = open_cap
    mask = boundary_vertex_mask(fo, len(vo))
    assert 0 < mask.sum() < len(vo)
    # The cut is at z ~ 0.5: boundary vertices are the highest ones.
    assert vo[mask, 2].min() > vo[~mask, 2].max() - 0.2


def test_surface_centroid_is_area_weighted():
    # A big triangle and a tiny far one: the area centroid sits near the big one.
    v = np.array([[0, 0, 0], [2, 0, 0], [0, 2, 0], [10, 0, 0], [10.01, 0, 0], [10, 0.01, 0]], float)
    f = np.array([[0, 1, 2], [3, 4, 5]])
    c = surface_centroid(v, f)
    assert np.linalg.norm(c - [2 / 3, 2 / 3, 0]) < 1e-3
    assert np.linalg.norm(v.mean(axis=0) - c) > 3
