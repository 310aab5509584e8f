"""Tests for jaxmark.mesh.zoo: the procedural shapes are clean, correctly shaped meshes of
fixed analytic surfaces, whatever the resolution or the tessellation.

The mesh checks below are written here, independently of the module, and
test_checks_catch_defects shows that each of them fails on a mesh with the defect it
looks for. The 200k-vertex "fine" shape is checked at 20k vertices (the same surface) in the
default run; its full-size checks are marked slow, except one quick build-and-count.
"""

from __future__ import annotations

import functools
import time

import igl
import numpy as np
import pytest
import trimesh
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import ConvexHull, cKDTree

from jaxmark.mesh import zoo
from jaxmark.mesh.zoo import TOPOLOGY, ZOO, zoo_mesh
from jaxmark.mesh.zoo.genus2 import genus2_function

# name -> (genus, boundary loops, components, default vertex-count range)
EXPECTED = {
    "torus": (1, 0, 1, (5_000, 30_000)),
    "genus2": (2, 0, 1, (5_000, 30_000)),
    "tube": (0, 2, 1, (5_000, 30_000)),
    "hemisphere": (0, 1, 1, (5_000, 30_000)),
    "plate": (0, 1, 1, (5_000, 30_000)),
    "capsule": (0, 0, 1, (5_000, 30_000)),
    "c_shape": (0, 0, 1, (5_000, 30_000)),
    "components": (0, 0, 3, (5_000, 30_000)),
    "coarse": (0, 0, 1, (800, 1_300)),
    "fine": (0, 0, 1, (180_000, 220_000)),
}
NAMES = list(EXPECTED)
# the resolution the default run checks each shape at ("fine": 20k, the same surface)
TEST_KW = {name: ({"n": 20_000} if name == "fine" else {}) for name in NAMES}


@functools.cache
def _build(name: str, **kw) -> tuple[np.ndarray, np.ndarray]:
    v, f = ZOO[name](**kw)
    v.flags.writeable = False
    f.flags.writeable = False
    return v, f


def build(name: str, **kw) -> tuple[np.ndarray, np.ndarray]:
    return _build(name, **{**TEST_KW[name], **kw})


def n_of(name: str) -> int:
    """The ``n`` the default run builds ``name`` with."""
    return TEST_KW[name].get("n", ZOO[name].__defaults__[0])


# ----------------------------------------------------------------------- mesh checks


def face_normals(v, f):
    return np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])


def face_areas(v, f):
    return 0.5 * np.linalg.norm(face_normals(v, f), axis=1)


def diagonal(v):
    return float(np.linalg.norm(v.max(0) - v.min(0)))


def mean_edge(v, f):
    return float(np.mean(np.linalg.norm(v[f] - v[np.roll(f, 1, axis=1)], axis=-1)))


def edge_counts(f):
    """Undirected edges and how many faces hold each."""
    und = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    n = int(f.max()) + 1
    keys, counts = np.unique(und[:, 0] * n + und[:, 1], return_counts=True)
    return np.stack([keys // n, keys % n], axis=1), counts


def directed_edges_unique(f) -> bool:
    """Each directed edge at most once: with edge-manifoldness, every interior edge is met
    once in each direction (a consistent orientation)."""
    d = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    return len(np.unique(d[:, 0] * (int(f.max()) + 1) + d[:, 1])) == len(d)


def n_components(f, n_v) -> int:
    e, _ = edge_counts(f)
    g = coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(n_v, n_v))
    return connected_components(g, directed=False)[0]


def boundary_loops(f, n_v) -> list[np.ndarray]:
    """The vertex sets of the boundary loops (each boundary vertex must be on two boundary
    edges: a pinched boundary fails the assertion)."""
    e, c = edge_counts(f)
    b = e[c == 1]
    if len(b) == 0:
        return []
    deg = np.bincount(b.ravel(), minlength=n_v)
    assert set(np.unique(deg[b.ravel()])) == {2}, "a boundary vertex on more than two edges"
    g = coo_matrix((np.ones(len(b)), (b[:, 0], b[:, 1])), shape=(n_v, n_v))
    _, lab = connected_components(g, directed=False)
    verts = np.unique(b)
    return [verts[lab[verts] == k] for k in np.unique(lab[verts])]


def euler(v, f) -> int:
    e, _ = edge_counts(f)
    return len(v) - len(e) + len(f)


def genus(v, f) -> float:
    """Total genus from chi = sum over components of (2 - 2 g - b)."""
    return (2 * n_components(f, len(v)) - len(boundary_loops(f, len(v))) - euler(v, f)) / 2


def fans_per_vertex(f, n_v) -> np.ndarray:
    """The number of face fans around each vertex (1 everywhere on a manifold mesh).

    Corners (a face at a vertex) are joined when their faces share an edge at that vertex.
    """
    m = len(f)
    start = f.ravel()  # corner 3 i + k sits at f[i, k] and starts the edge to f[i, k + 1]
    end = np.roll(f, -1, axis=1).ravel()
    corner_end = (3 * np.arange(m)[:, None] + (np.arange(3) + 1) % 3).ravel()
    key = np.minimum(start, end) * n_v + np.maximum(start, end)
    order = np.argsort(key, kind="stable")
    ks = key[order]
    pair = np.nonzero(ks[1:] == ks[:-1])[0]
    h1, h2 = order[pair], order[pair + 1]
    # h1 = a -> b, h2 = b -> a: join the corners at a and those at b
    rows = np.r_[h1, corner_end[h1]]
    cols = np.r_[corner_end[h2], h2]
    g = coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(3 * m, 3 * m))
    _, lab = connected_components(g, directed=False)
    fans = np.zeros(n_v, np.int64)
    vert_of_fan = np.zeros(lab.max() + 1, np.int64)
    vert_of_fan[lab] = start
    np.add.at(fans, vert_of_fan, 1)
    return fans


def signed_volume(v, f) -> float:
    return float(np.einsum("ij,ij->", v[f].mean(axis=1), face_normals(v, f)) / 6.0)


def fold_cosines(v, f) -> np.ndarray:
    """The cosines of the angles between the normals of the faces across each interior edge."""
    n = face_normals(v, f)
    n = n / np.linalg.norm(n, axis=1, keepdims=True)
    und = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    fid = np.tile(np.arange(len(f)), 3)
    o = np.lexsort((und[:, 1], und[:, 0]))
    same = (und[o][1:] == und[o][:-1]).all(axis=1)
    return np.einsum("ij,ij->i", n[fid[o][1:][same]], n[fid[o][:-1][same]])


def moments(v, f) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues (ascending) of the area-weighted covariance of the surface, and the
    normalized third moments (skewness) along the matching principal axes."""
    a = face_areas(v, f)
    c = v[f].mean(axis=1)
    w = a / a.sum()
    d = c - w @ c
    cov = (d * w[:, None]).T @ d
    ev, evec = np.linalg.eigh(cov)
    skew = (w @ (d @ evec) ** 3) / ev**1.5
    return ev, skew


def asymmetric(v, f) -> bool:
    """Covariance eigenvalues pairwise distinct by > 2 % and third moments along every
    principal axis away from 0."""
    ev, skew = moments(v, f)
    return bool(np.all(np.diff(ev) / ev[1:] > 0.02) and np.all(np.abs(skew) > 0.01))


def surface_gap(v_from, v_to, f_to) -> float:
    """The largest distance from the points ``v_from`` to the mesh (v_to, f_to)."""
    d2, _, _ = igl.point_mesh_squared_distance(
        np.ascontiguousarray(v_from, dtype=np.float64), v_to, f_to
    )
    return float(np.sqrt(d2.max()))


def same_surface(a, b, tol: float = 4e-3) -> bool:
    """Two meshes of one surface: areas within 1 %, and each one's vertices within ``tol``
    (of the bounding-box diagonal) of the other's surface."""
    (va, fa), (vb, fb) = a, b
    area = abs(face_areas(va, fa).sum() / face_areas(vb, fb).sum() - 1.0)
    diag = diagonal(va)
    gap = max(surface_gap(va, vb, fb), surface_gap(vb, va, fa))
    return bool(area < 0.01 and gap < tol * diag)


def check_clean(v, f) -> None:
    """float64 / int64 arrays, finite, no degenerate faces, every vertex referenced, no
    duplicate vertices or faces."""
    assert v.dtype == np.float64 and v.ndim == 2 and v.shape[1] == 3
    assert f.dtype == np.int64 and f.ndim == 2 and f.shape[1] == 3
    assert np.isfinite(v).all()
    assert f.min() >= 0 and f.max() < len(v)
    assert (f[:, 0] != f[:, 1]).all() and (f[:, 1] != f[:, 2]).all() and (f[:, 2] != f[:, 0]).all()
    a = face_areas(v, f)
    assert a.min() > 1e-3 * a.mean(), "a degenerate face"
    assert np.array_equal(np.unique(f), np.arange(len(v))), "an unreferenced vertex"
    assert len(cKDTree(v).query_pairs(1e-3 * mean_edge(v, f))) == 0, "duplicate vertices"
    fs = np.sort(f, axis=1)
    assert len(np.unique((fs[:, 0] * len(v) + fs[:, 1]) * len(v) + fs[:, 2])) == len(f), (
        "duplicate faces"
    )


def check_manifold(v, f) -> None:
    """Edge-manifold, consistently oriented, one fan of faces around every vertex."""
    _, c = edge_counts(f)
    assert c.min() >= 1 and c.max() <= 2, "an edge in more than two faces"
    assert directed_edges_unique(f), "inconsistent orientation"
    assert (fans_per_vertex(f, len(v)) == 1).all(), "a non-manifold vertex"


def check_topology(name, v, f) -> None:
    g, b, c, _ = EXPECTED[name]
    assert n_components(f, len(v)) == c
    assert len(boundary_loops(f, len(v))) == b
    assert euler(v, f) == 2 * c - 2 * g - b
    assert genus(v, f) == g


def component_meshes(v, f):
    e, _ = edge_counts(f)
    g = coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(len(v), len(v)))
    _, lab = connected_components(g, directed=False)
    for k in np.unique(lab):
        yield v, f[lab[f[:, 0]] == k]


# ------------------------------------------------------------------------------ tests


def test_registry():
    assert list(ZOO) == NAMES
    assert set(TOPOLOGY) == set(NAMES)
    for name in NAMES:
        assert TOPOLOGY[name] == EXPECTED[name][:3]
    for name in zoo.__all__:
        assert hasattr(zoo, name)
    v, f = zoo_mesh("coarse", n=700, jitter=0.2, seed=4)
    v2, f2 = zoo.coarse_blob(n=700, jitter=0.2, seed=4)
    assert np.array_equal(v, v2) and np.array_equal(f, f2)
    with pytest.raises(ValueError, match="unknown zoo shape"):
        zoo_mesh("teapot")
    with pytest.raises(ValueError, match="jitter"):
        zoo_mesh("torus", jitter=0.5)
    with pytest.raises(ValueError, match="at least"):
        zoo_mesh("genus2", n=500)


@pytest.mark.parametrize("name", NAMES)
def test_clean_arrays(name):
    check_clean(*build(name))


@pytest.mark.parametrize("name", NAMES)
def test_manifold_and_oriented(name):
    check_manifold(*build(name))


@pytest.mark.parametrize("name", NAMES)
def test_topology(name):
    check_topology(name, *build(name))


@pytest.mark.parametrize("name", NAMES)
def test_outward_and_unfolded(name):
    v, f = build(name)
    assert fold_cosines(v, f).min() > 0.0, "a folded (flipped) triangle"
    n = face_normals(v, f)
    c = v[f].mean(axis=1)
    if EXPECTED[name][1] == 0:
        for vc, fc in component_meshes(v, f):
            assert signed_volume(vc, fc) > 0.0
    elif name == "plate":
        assert (n[:, 2] > 0).all()
    elif name == "tube":
        # away from the axis: the tube's axis runs from z = 0 to z = 2.6
        loops = sorted(boundary_loops(f, len(v)), key=lambda b: v[b, 2].mean())
        axis = np.array([v[b].mean(axis=0) for b in loops])
        s = np.clip(c[:, 2] / 2.6, 0.0, 1.0)[:, None]
        radial = c - (axis[0] + s * (axis[1] - axis[0]))
        radial[:, 2] = 0.0
        assert np.mean(np.einsum("ij,ij->i", n, radial) > 0) > 0.99
    elif name == "hemisphere":
        rim = boundary_loops(f, len(v))[0]
        assert np.mean(np.einsum("ij,ij->i", n, c - v[rim].mean(axis=0)) > 0) > 0.99


@pytest.mark.parametrize("name", NAMES)
def test_vertex_counts(name):
    lo, hi = EXPECTED[name][3]
    n_default = ZOO[name].__defaults__[0]
    assert lo <= n_default <= hi
    if name != "fine":
        assert lo <= len(build(name)[0]) <= hi
    for n in (3_000, 12_000):
        assert abs(len(build(name, n=n)[0]) / n - 1.0) < 0.15


@pytest.mark.parametrize("name", NAMES)
def test_resolutions_sample_one_surface(name):
    n0 = n_of(name)
    a = build(name)
    b = build(name, n=int(2.5 * n0))
    assert len(b[0]) > 2 * len(a[0])
    check_manifold(*b)
    check_topology(name, *b)
    assert same_surface(a, b)


@pytest.mark.parametrize("name", NAMES)
def test_jitter_gives_an_independent_tessellation(name):
    a = build(name)
    j = build(name, jitter=0.35, seed=7)
    check_clean(*j)
    check_manifold(*j)
    check_topology(name, *j)
    assert fold_cosines(*j).min() > 0.0
    assert same_surface(a, j)
    # different points of the surface, not the same samples
    dist, _ = cKDTree(a[0]).query(j[0])
    assert np.median(dist) > 0.1 * mean_edge(*a)
    j2 = build(name, jitter=0.35, seed=8)
    assert len(j2[0]) != len(j[0]) or not np.allclose(j2[0], j[0])
    v0, f0 = ZOO[name](**TEST_KW[name])
    assert np.array_equal(v0, a[0]) and np.array_equal(f0, a[1])  # jitter=0 is deterministic


@pytest.mark.parametrize("name", NAMES)
def test_asymmetric(name):
    v, f = build(name)
    ev, skew = moments(v, f)
    assert asymmetric(v, f), (ev, skew)
    assert np.abs(skew).max() > 0.03


@pytest.mark.parametrize("name", NAMES)
def test_relief_is_a_few_percent(name):
    v, f = build(name)
    v0, f0 = build(name, relief=0.0)
    gap = surface_gap(v, v0, f0) / diagonal(v)
    assert 0.01 < gap < 0.05
    assert not same_surface((v, f), (v0, f0))


def test_tube_boundaries_are_the_two_ends():
    v, f = build("tube")
    z = sorted(v[b, 2].mean() for b in boundary_loops(f, len(v)))
    assert z == pytest.approx([0.0, 2.6], abs=1e-9)
    for b in boundary_loops(f, len(v)):
        assert np.ptp(v[b, 2]) < 1e-9


def test_plate_is_a_thin_height_field_over_an_elongated_domain():
    v, f = build("plate")
    ext = np.ptp(v, axis=0)
    assert ext[2] < 0.2 * ext[1] and ext[0] > 1.2 * ext[1]
    # a height field: the projection onto the xy plane is a planar triangulation
    assert (face_normals(v, f)[:, 2] > 0).all()
    rim = v[boundary_loops(f, len(v))[0], :2]
    hull = ConvexHull(rim)
    assert hull.volume < 0.97 * ext[0] * ext[1]  # not a rectangle


def test_capsule_is_elongated_and_bent():
    v, f = build("capsule")
    _, evec = np.linalg.eigh(np.cov((v - v.mean(0)).T))
    ext = np.ptp(v @ evec, axis=0)
    assert ext[2] / ext[0] > 4.0
    assert signed_volume(v, f) < 0.85 * ConvexHull(v).volume


def test_c_shape_is_not_star_shaped():
    v, f = build("c_shape")
    c = v[f].mean(axis=1).T @ face_areas(v, f) / face_areas(v, f).sum()
    wn = igl.winding_number(v, f, c[None, :])
    assert abs(wn[0]) < 0.05  # the centroid lies outside the body
    assert signed_volume(v, f) < 0.6 * ConvexHull(v).volume


def test_components_have_one_clearly_largest():
    v, f = build("components")
    areas = sorted(face_areas(vc, fc).sum() for vc, fc in component_meshes(v, f))
    assert len(areas) == 3
    assert areas[2] > 2.0 * areas[1] and areas[1] > 1.5 * areas[0]


def test_genus2_vertices_lie_on_the_implicit_surface():
    v, f = build("genus2")
    fun = genus2_function(1.0)
    assert np.abs(fun(v)).max() < 1e-6 * diagonal(v)
    vj, _ = build("genus2", jitter=0.35, seed=7)
    assert np.abs(fun(vj)).max() < 1e-6 * diagonal(vj)


def test_fine_builds_fast_with_about_200k_vertices():
    t = time.perf_counter()
    v, f = zoo.fine_blob()
    elapsed = time.perf_counter() - t
    assert 180_000 <= len(v) <= 220_000 and len(f) == 2 * len(v) - 4
    assert elapsed < 10.0


@pytest.mark.slow
def test_fine_full_size():
    v, f = zoo.fine_blob()
    check_clean(v, f)
    check_manifold(v, f)
    check_topology("fine", v, f)
    assert signed_volume(v, f) > 0 and fold_cosines(v, f).min() > 0.0
    assert asymmetric(v, f)
    assert same_surface((v, f), build("fine"))
    assert same_surface((v, f), zoo.fine_blob(jitter=0.35, seed=1))


# ------------------------------------------------------------- the checks can fail


def _ellipsoid():
    s = trimesh.creation.icosphere(subdivisions=4)
    return np.asarray(s.vertices) * [1.5, 1.0, 0.7], np.asarray(s.faces, dtype=np.int64)


@pytest.mark.parametrize(
    "defect",
    ["flipped face", "hole", "duplicate vertex", "unreferenced vertex", "pinched vertex"],
)
def test_checks_catch_defects(defect):
    v, f = (np.array(a) for a in build("coarse"))
    check_clean(v, f)
    check_manifold(v, f)
    check_topology("coarse", v, f)
    if defect == "flipped face":
        f[10] = f[10, ::-1]
        with pytest.raises(AssertionError, match="orientation"):
            check_manifold(v, f)
    elif defect == "hole":
        f = f[1:]
        with pytest.raises(AssertionError):
            check_topology("coarse", v, f)
    elif defect == "duplicate vertex":
        v = np.vstack([v, v[f[0, 0]]])
        f[0, 0] = len(v) - 1
        with pytest.raises(AssertionError, match="duplicate vertices"):
            check_clean(v, f)
    elif defect == "unreferenced vertex":
        v = np.vstack([v, [10.0, 0.0, 0.0]])
        with pytest.raises(AssertionError, match="unreferenced"):
            check_clean(v, f)
    else:  # two closed bodies glued at one vertex
        w = v + [10.0, 0.0, 0.0]
        g = f + len(v)
        g[g == len(v)] = 0
        vv = np.vstack([v, w])
        ff = np.vstack([f, g])
        with pytest.raises(AssertionError, match="non-manifold vertex"):
            check_manifold(vv, ff)


def test_asymmetry_and_surface_checks_can_fail():
    ev_v, ev_f = _ellipsoid()
    assert not asymmetric(ev_v, ev_f)  # distinct eigenvalues, but no third moments
    s = trimesh.creation.icosphere(subdivisions=3)
    assert not asymmetric(np.asarray(s.vertices) + 0.3 * np.asarray(s.vertices) ** 3, s.faces)
    a = build("torus")
    assert not same_surface(a, (a[0] * 1.02, a[1]))
    assert not same_surface(a, build("torus", relief=0.5))
    with pytest.raises(AssertionError):
        check_topology("torus", *build("capsule"))
