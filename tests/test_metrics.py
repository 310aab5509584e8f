"""Metrics against closed forms: identical meshes, shifted planes, concentric spheres."""

import numpy as np
import pytest
import trimesh

from jaxmark.metrics import (
    bounding_box_diagonal,
    hausdorff_distance,
    mrms,
    point_to_surface_distance,
    sample_surface,
    surface_distance,
    vertex_rms,
)


def _grid(n=11, z=0.0):
    x, y = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n))
    v = np.stack([x.ravel(), y.ravel(), np.full(n * n, z)], axis=1)
    i = np.arange(n - 1)
    a = (i[None, :] + n * i[:, None]).ravel()
    f = np.concatenate([np.stack([a, a + 1, a + n + 1], 1), np.stack([a, a + n + 1, a + n], 1)])
    return v, f


def _sphere(subdivisions, radius):
    m = trimesh.creation.icosphere(subdivisions=subdivisions, radius=radius)
    return np.asarray(m.vertices, dtype=np.float64), np.asarray(m.faces, dtype=np.int64)


def _sagitta(v, f, radius):
    """Largest radial gap between an inscribed polyhedron and its sphere: every point of
    the mesh has radius in [radius - gap, radius] (its faces' planes are at least
    radius - gap from the centre), so the mesh is within ``gap`` of the sphere."""
    t = v[f]
    n = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
    h = np.abs(np.einsum("ij,ij->i", n, t[:, 0])) / np.linalg.norm(n, axis=1)
    return radius - h.min()


@pytest.fixture(scope="module")
def bumpy():
    v, f = _sphere(4, 1.0)
    r = 1.0 + 0.05 * np.sin(5 * v[:, 0]) * np.sin(4 * v[:, 1])
    return v * r[:, None], f


def test_identical_meshes_give_zero(bumpy):
    v, f = bumpy
    d = surface_distance(v, f, v, f, n_samples=20_000)
    assert d.mrms < 1e-12 and d.hausdorff < 1e-12
    assert mrms(v, f, v, f, n_samples=5_000) < 1e-12
    assert vertex_rms(v, v) == 0.0


@pytest.mark.parametrize("sampling", ["stratified", "random"])
def test_plane_against_shifted_plane(sampling):
    delta = 0.01
    va, fa = _grid(z=0.0)
    vb, fb = _grid(n=7, z=delta)  # a different tessellation of the same square
    d = surface_distance(va, fa, vb, fb, n_samples=20_000, sampling=sampling)
    for x in (d.rms_ab, d.rms_ba, d.mean_ab, d.mean_ba, d.max_ab, d.max_ba):
        assert x == pytest.approx(delta, abs=1e-12)
    assert d.diagonal == pytest.approx(np.sqrt(2))
    assert d.mrms == pytest.approx(delta / np.sqrt(2), abs=1e-12)
    absolute, relative = hausdorff_distance(va, fa, vb, fb, n_samples=5_000, sampling=sampling)
    assert absolute == pytest.approx(delta, abs=1e-12)
    assert relative == pytest.approx(delta / np.sqrt(2), abs=1e-12)


@pytest.mark.parametrize("sampling", ["stratified", "random"])
def test_concentric_spheres(sampling):
    r1, r2 = 1.0, 1.05
    va, fa = _sphere(4, r1)
    vb, fb = _sphere(3, r2)
    ea, eb = _sagitta(va, fa, r1), _sagitta(vb, fb, r2)
    assert ea + eb < 0.01  # the bound is tight next to |r1 - r2| = 0.05
    d = surface_distance(va, fa, vb, fb, n_samples=30_000, sampling=sampling)
    lo, hi = abs(r2 - r1) - ea - eb, abs(r2 - r1) + ea + eb
    for x in (d.rms_ab, d.rms_ba, d.max_ab, d.max_ba, d.mean_ab, d.mean_ba):
        assert lo <= x <= hi
    diag = bounding_box_diagonal(va)
    assert diag == pytest.approx(2 * np.sqrt(3) * r1, rel=0.2)
    assert lo / diag <= d.mrms <= hi / diag
    assert d.mrms == pytest.approx(max(d.rms_ab, d.rms_ba) / diag)


def test_sampling_is_area_uniform():
    # Two triangles with areas 1 and 3.
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 2, 0], [5, 0, 0], [8, 0, 0], [5, 2, 0]], float)
    f = np.array([[0, 1, 2], [3, 4, 5]])
    for sampling in ("random", "stratified"):
        p, face = sample_surface(v, f, 40_000, seed=1, sampling=sampling)
        assert p.shape == (40_000, 3)
        assert abs(np.mean(face == 1) - 0.75) < 0.01
        np.testing.assert_allclose(point_to_surface_distance(p, v, f), 0.0, atol=1e-12)
        # Uniform inside a triangle: the sample mean is its centroid.
        np.testing.assert_allclose(p[face == 0].mean(axis=0), v[f[0]].mean(axis=0), atol=0.01)
    _, face = sample_surface(v, f, 1001, seed=2, sampling="stratified")
    assert np.sum(face == 1) in (750, 751)


def test_seeded(bumpy):
    v, f = bumpy
    w = v * 1.01
    a = surface_distance(v, f, w, f, n_samples=5_000, seed=3)
    b = surface_distance(v, f, w, f, n_samples=5_000, seed=3)
    c = surface_distance(v, f, w, f, n_samples=5_000, seed=4)
    assert a == b
    assert a != c


def test_vertex_rms():
    v = np.random.default_rng(0).uniform(size=(100, 3))
    w = v + [0.3, 0.4, 0.0]
    assert vertex_rms(v, w) == pytest.approx(0.5)
    assert vertex_rms(v, w, relative=True) == pytest.approx(0.5 / bounding_box_diagonal(v))
    with pytest.raises(ValueError):
        vertex_rms(v, w[:-1])


def test_against_pymeshlab(bumpy):
    pymeshlab = pytest.importorskip("pymeshlab")
    v, f = bumpy
    rng = np.random.default_rng(5)
    w = v + rng.uniform(-0.003, 0.003, v.shape)
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=v, face_matrix=f.astype(np.int32)))
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=w, face_matrix=f.astype(np.int32)))
    kwargs = dict(sampledmesh=0, targetmesh=1, samplenum=50_000)
    if hasattr(ms, "get_hausdorff_distance"):
        res = ms.get_hausdorff_distance(**kwargs)
    else:  # older pymeshlab
        res = ms.apply_filter("hausdorff_distance", **kwargs)
    d = surface_distance(v, f, w, f, n_samples=50_000)
    assert d.rms_ab == pytest.approx(res["RMS"], rel=0.1)
    assert d.max_ab == pytest.approx(res["max"], rel=0.25)
