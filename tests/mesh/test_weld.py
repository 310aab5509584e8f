"""The surface the faces describe: coincident corners welded, the winding made consistent."""

import numpy as np
import pytest

import jaxmark
from jaxmark.mesh.weld import analysis_faces
from jaxmark.mesh.zoo import zoo_mesh


@pytest.fixture(scope="module")
def torus():
    v, f = zoo_mesh("torus")
    return np.asarray(v, dtype=np.float64), np.asarray(f, dtype=np.int64)


def _soup(v, f):
    return v[f].reshape(-1, 3), np.arange(3 * len(f)).reshape(-1, 3)


@pytest.mark.parametrize("name", ["torus", "tube", "components"])
def test_a_clean_mesh_is_its_own_analysis_mesh(name):
    """Nothing to weld or orient: the face array itself."""
    v, f = zoo_mesh(name)
    faces = np.asarray(f, dtype=np.int64)
    out, rep = analysis_faces(v, faces)
    assert out is faces
    assert np.array_equal(rep, np.arange(len(v)))


def test_a_grid_that_repeats_coordinates_is_its_own_analysis_mesh():
    """A regular grid repeats every x (and y) many times, so its rows go through the
    full comparison; no two vertices coincide, and nothing changes."""
    n = 30
    x, y = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n), indexing="ij")
    v = np.stack([x.ravel(), y.ravel(), 0.1 * np.sin(6 * x.ravel())], axis=1)
    i = np.arange(n - 1)[:, None] * n + np.arange(n - 1)[None, :]
    quads = np.stack([i, i + n, i + n + 1, i + 1], axis=-1).reshape(-1, 4)
    faces = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
    out, rep = analysis_faces(v, faces)
    assert out is faces and np.array_equal(rep, np.arange(len(v)))
    v2 = v.copy()
    v2[5] = v2[6]  # two grid vertices made to coincide: welded
    out2, rep2 = analysis_faces(v2, faces)
    assert rep2[6] == 5 and np.array_equal(np.delete(rep2, 6), np.delete(np.arange(len(v)), 6))


def test_a_soup_welds_back_to_its_triangles(torus):
    v, f = torus
    sv, sf = _soup(v, f)
    out, rep = analysis_faces(sv, sf)
    assert np.array_equal(sv[out], v[f])  # the same triangles, corners and winding
    assert np.array_equal(sv[rep], sv)  # every vertex follows one at its own position
    assert len(np.unique(out)) == len(v)  # one analysis vertex per original vertex


def test_faces_welded_to_a_point_are_dropped(torus):
    v, f = torus
    sv, sf = _soup(v, f)
    sv[sf[0, 1]] = sv[sf[0, 0]]  # face 0's second corner moved onto its first
    out, _ = analysis_faces(sv, sf)
    assert len(out) == len(f) - 1
    assert np.all((out[:, 0] != out[:, 1]) & (out[:, 1] != out[:, 2]) & (out[:, 0] != out[:, 2]))


def test_the_winding_follows_the_majority_of_the_faces(torus):
    v, f = torus
    fl = f.copy()
    bad = np.random.default_rng(0).choice(len(f), len(f) // 20, replace=False)
    fl[bad] = fl[bad, ::-1]
    out, _ = analysis_faces(v, fl)
    assert np.array_equal(out, f)


def test_a_soup_embeds_and_its_copies_move_together(torus):
    v, f = torus
    sv, sf = _soup(v, f)
    params = jaxmark.Params(analysis="surface")
    marked = jaxmark.embed(jaxmark.Mesh(vertices=sv, faces=sf), "weld key", params)
    mv = np.asarray(marked.vertices)
    assert np.array_equal(marked.faces, sf)  # the file's own structure is kept
    # The copies of each corner moved as one: welding the marked soup gives the torus.
    corners = mv[sf]  # (m, 3, 3)
    first = np.full((len(v), 3), np.nan)
    first[f.ravel()] = corners.reshape(-1, 3)
    np.testing.assert_array_equal(first[f], corners)
    assert np.abs(mv - sv).max() > 0
    assert jaxmark.detect(marked, "weld key", params).d_low >= 0.99
    # The marked torus read with its welded connectivity is the same surface.
    assert jaxmark.detect(jaxmark.Mesh(vertices=first, faces=f), "weld key", params).d_low >= 0.99
