"""Subdivision: vertex and face counts, and what each scheme does to the geometry."""

import numpy as np
import pytest

from jaxmark.attacks._mesh import boundary_vertex_mask, unique_edges, vertex_valence
from jaxmark.attacks.subdivision import loop_subdivision, midpoint_subdivision, sqrt3_subdivision

MESHES = ["small_sphere", "torus", "open_cap", "box"]


def _closed(faces, helpers):
    return (helpers.edge_face_counts(faces) == 2).all()


def _oriented(faces):
    """Every directed edge appears at most once (consistent orientation)."""
    he = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    return len(np.unique(he, axis=0)) == len(he)


@pytest.mark.parametrize("attack", [loop_subdivision, midpoint_subdivision])
@pytest.mark.parametrize("mesh", MESHES)
def test_one_to_four_counts(attack, mesh, request, valid_mesh, helpers):
    v, f = request.getfixturevalue(mesh)
    n_edges = len(unique_edges(f)[0])
    u, g = attack(v, f, iterations=1)
    valid_mesh(u, g, manifold=True, no_unreferenced=True)
    assert len(u) == len(v) + n_edges
    assert len(g) == 4 * len(f)
    assert _closed(g, helpers) == _closed(f, helpers)
    assert _oriented(g)


def test_midpoint_keeps_geometry(small_sphere):
    v, f = small_sphere
    u, _ = midpoint_subdivision(v, f)
    np.testing.assert_array_equal(u[: len(v)], v)
    edges = unique_edges(f)[0]
    mid = np.sort(((v[edges[:, 0]] + v[edges[:, 1]]) / 2).round(12), axis=0)
    np.testing.assert_allclose(np.sort(u[len(v) :].round(12), axis=0), mid, atol=1e-12)


def test_loop_moves_old_vertices(small_sphere):
    v, f = small_sphere
    u, _ = loop_subdivision(v, f)
    assert not np.allclose(u[: len(v)], v)
    assert np.linalg.norm(u[: len(v)] - v, axis=1).max() < 0.1


@pytest.mark.parametrize("mesh", MESHES)
def test_sqrt3_counts_and_topology(mesh, request, valid_mesh, helpers):
    v, f = request.getfixturevalue(mesh)
    u, g = sqrt3_subdivision(v, f, iterations=1)
    valid_mesh(u, g, manifold=True, no_unreferenced=True)
    assert len(u) == len(v) + len(f)
    assert len(g) == 3 * len(f)
    assert _closed(g, helpers) == _closed(f, helpers)
    assert _oriented(g)
    # Inserted vertices are the old face centroids.
    np.testing.assert_allclose(u[len(v) :], v[f].mean(axis=1), atol=1e-14)
    if _closed(f, helpers):
        assert helpers.signed_volume(u, g) > 0
        # After the flips an inserted vertex joins its face's 3 corners and the 3
        # neighbouring centroids; an old vertex keeps its valence.
        valence = vertex_valence(g, len(u))
        assert (valence[len(v) :] == 6).all()
        np.testing.assert_array_equal(valence[: len(v)], vertex_valence(f, len(v)))


def test_sqrt3_two_steps(small_sphere, valid_mesh):
    v, f = small_sphere
    u, g = sqrt3_subdivision(v, f, iterations=2)
    valid_mesh(u, g, manifold=True)
    assert len(u) == len(v) + len(f) + 3 * len(f)
    assert len(g) == 9 * len(f)


def test_sqrt3_relaxation_and_boundary(open_cap, grid):
    v, f = open_cap
    u, _ = sqrt3_subdivision(v, f)
    boundary = boundary_vertex_mask(f, len(v))
    np.testing.assert_array_equal(u[: len(v)][boundary], v[boundary])
    # An interior vertex moves by Kobbelt's rule.
    i = int(np.flatnonzero(~boundary)[0])
    nbrs = np.unique(f[(f == i).any(axis=1)])
    nbrs = nbrs[nbrs != i]
    n = len(nbrs)
    alpha = (4 - 2 * np.cos(2 * np.pi / n)) / 9
    np.testing.assert_allclose(u[i], (1 - alpha) * v[i] + alpha * v[nbrs].mean(axis=0), atol=1e-14)
    # A flat grid stays flat.
    gv, gf = grid
    w, h = sqrt3_subdivision(gv, gf, iterations=2)
    np.testing.assert_array_equal(w[:, 2], 0.0)
    assert len(h) == 9 * len(gf)


@pytest.mark.parametrize("attack", [loop_subdivision, midpoint_subdivision, sqrt3_subdivision])
def test_unreferenced_vertices_stay_finite_and_in_place(attack, small_sphere):
    """An unreferenced vertex (the bunny has 1,113) has no neighbours: Loop's
    averaging made it NaN; it is kept where it was, and the surface is unchanged."""
    v, f = small_sphere
    extra = np.array([[3.0, -2.0, 1.0], [0.5, 4.0, -1.0]])
    v2 = np.vstack([v, extra])
    u, g = attack(v2, f, iterations=1)
    u_ref, g_ref = attack(v, f, iterations=1)
    assert np.isfinite(u).all()
    np.testing.assert_array_equal(u[len(v) : len(v) + 2], extra)
    # The referenced part is the same subdivision, up to the shifted new-vertex indices.
    np.testing.assert_allclose(u[: len(v)], u_ref[: len(v)], atol=1e-12)
    np.testing.assert_allclose(u[len(v) + 2 :], u_ref[len(v) :], atol=1e-12)
    assert len(g) == len(g_ref)


def test_a_repeated_vertex_is_not_its_own_neighbour():
    # One adjacency for the package: a face with a repeated vertex adds only its
    # distinct edges (before, the attacks' own adjacency gave vertex 0 a self-loop
    # of weight 2, so its umbrella average counted itself twice).
    from jaxmark.attacks import umbrella_matrix
    from jaxmark.mesh import adjacency

    f = np.array([[0, 1, 2], [0, 0, 3], [1, 2, 3]])
    a = adjacency(4, f).toarray()
    assert np.all(np.diag(a) == 0) and a.sum() == 12
    w, valence = umbrella_matrix(f, 4)
    np.testing.assert_array_equal(valence, vertex_valence(f, 4))
    np.testing.assert_array_equal(valence, [3, 3, 3, 3])
    np.testing.assert_allclose(np.asarray(w.sum(axis=1)).ravel(), 1.0)
    assert w.diagonal().max() == 0
