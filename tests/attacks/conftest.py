"""Procedural meshes and mesh-validity checks for the attack tests."""

import igl
import numpy as np
import pytest
import trimesh


def _arrays(mesh):
    return np.asarray(mesh.vertices, dtype=np.float64), np.asarray(mesh.faces, dtype=np.int64)


def make_bumpy_sphere(subdivisions=4, seed=0):
    """Icosphere with a smooth radial bump pattern plus small per-vertex radial jitter."""
    v, f = _arrays(trimesh.creation.icosphere(subdivisions=subdivisions))
    rng = np.random.default_rng(seed)
    r = 1.0 + 0.08 * np.sin(6 * v[:, 0]) * np.sin(5 * v[:, 1]) * np.sin(4 * v[:, 2])
    r += 0.01 * rng.uniform(-1.0, 1.0, len(v))
    return v * r[:, None], f


def make_open_cap(subdivisions=4):
    """Bumpy sphere with the cap z > 0.5 cut away: one boundary loop."""
    v, f = make_bumpy_sphere(subdivisions)
    f = f[v[f].mean(axis=1)[:, 2] < 0.5]
    v, f, _, _ = igl.remove_unreferenced(v, f)
    return np.asarray(v), np.asarray(f, dtype=np.int64)


def make_grid(n=12, z=0.0):
    """Flat (n x n)-vertex grid on [0, 1]^2 at height z, 2 (n-1)^2 triangles, upward normal."""
    x, y = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n), indexing="xy")
    v = np.stack([x.ravel(), y.ravel(), np.full(n * n, z)], axis=1)
    i = np.arange(n - 1)
    a = (i[None, :] + n * i[:, None]).ravel()
    f = np.concatenate([np.stack([a, a + 1, a + n + 1], 1), np.stack([a, a + n + 1, a + n], 1)])
    return v, f.astype(np.int64)


@pytest.fixture(scope="session")
def bumpy_sphere():
    return make_bumpy_sphere(4)


@pytest.fixture(scope="session")
def small_sphere():
    return make_bumpy_sphere(3)


@pytest.fixture(scope="session")
def torus():
    return _arrays(trimesh.creation.torus(1.0, 0.35, major_sections=48, minor_sections=24))


@pytest.fixture(scope="session")
def box():
    v, f = _arrays(trimesh.creation.box(extents=(2.0, 1.0, 0.5)))
    v, f = igl.upsample(v, f, 3)
    return np.asarray(v), np.asarray(f, dtype=np.int64)


@pytest.fixture(scope="session")
def open_cap():
    return make_open_cap(4)


@pytest.fixture(scope="session")
def grid():
    return make_grid()


def edge_face_counts(faces):
    e = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    _, counts = np.unique(e, axis=0, return_counts=True)
    return counts


def signed_volume(v, f):
    t = v[f]
    return np.einsum("ij,ij->i", t[:, 0], np.cross(t[:, 1], t[:, 2])).sum() / 6.0


def assert_valid_mesh(v, f, *, manifold=False, no_unreferenced=False):
    """Shapes and dtypes, finite coordinates, indices in range, no degenerate or duplicate
    faces; optionally every edge in at most two faces and every vertex used."""
    assert v.ndim == 2 and v.shape[1] == 3 and v.dtype == np.float64
    assert f.ndim == 2 and f.shape[1] == 3 and np.issubdtype(f.dtype, np.integer)
    assert np.isfinite(v).all()
    assert len(f) > 0
    assert f.min() >= 0 and f.max() < len(v)
    assert not ((f[:, 0] == f[:, 1]) | (f[:, 1] == f[:, 2]) | (f[:, 2] == f[:, 0])).any()
    assert len(np.unique(np.sort(f, axis=1), axis=0)) == len(f), "duplicate faces"
    if manifold:
        assert edge_face_counts(f).max() <= 2, "an edge has more than two faces"
    if no_unreferenced:
        assert np.unique(f).size == len(v), "unreferenced vertices"


@pytest.fixture(scope="session")
def valid_mesh():
    return assert_valid_mesh


@pytest.fixture(scope="session")
def helpers():
    class H:
        edge_face_counts = staticmethod(edge_face_counts)
        signed_volume = staticmethod(signed_volume)
        make_grid = staticmethod(make_grid)
        make_bumpy_sphere = staticmethod(make_bumpy_sphere)

    return H
