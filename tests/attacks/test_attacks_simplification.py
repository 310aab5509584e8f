"""Simplification reaches its target count and stays edge-manifold.

Tolerance: the count reached (referenced vertices or unique edges) is within
max(2, 1 % of the goal) of ``round((1 - reduction) * start)``. On a closed mesh the edge
count is a multiple of 3 (2 E = 3 F with F even), so an edge goal can be missed by 1-2.
"""

from pathlib import Path

import numpy as np
import pytest

from jaxmark.attacks.simplification import element_count, simplification
from jaxmark.metrics import hausdorff_distance

CASES = [("vertices", 0.2), ("vertices", 0.6), ("edges", 0.5), ("edges", 0.975)]


def _check(v, f, u, g, count, reduction, valid_mesh):
    valid_mesh(u, g, manifold=True, no_unreferenced=True)
    goal = round((1 - reduction) * element_count(v, f, count))
    reached = element_count(u, g, count)
    assert abs(reached - goal) <= max(2, 0.01 * goal), (reached, goal)


@pytest.mark.parametrize("method", ["fast_simplification", "qslim"])
@pytest.mark.parametrize("count,reduction", CASES)
@pytest.mark.parametrize("mesh", ["bumpy_sphere", "torus", "open_cap"])
def test_target_and_manifold(mesh, count, reduction, method, request, valid_mesh):
    v, f = request.getfixturevalue(mesh)
    u, g = simplification(v, f, reduction=reduction, count=count, method=method)
    _check(v, f, u, g, count, reduction, valid_mesh)


def test_geometry_stays_close(bumpy_sphere):
    v, f = bumpy_sphere
    u, g = simplification(v, f, reduction=0.6)
    _, relative = hausdorff_distance(v, f, u, g, n_samples=20_000)
    assert relative < 0.02


def test_faces_count_and_identity(bumpy_sphere, valid_mesh):
    v, f = bumpy_sphere
    u, g = simplification(v, f, reduction=0.5, count="faces")
    valid_mesh(u, g, manifold=True)
    assert abs(len(g) - len(f) // 2) <= 2
    u, g = simplification(v, f, reduction=0.0)
    np.testing.assert_array_equal(u, v)
    np.testing.assert_array_equal(g, f)
    with pytest.raises(ValueError):
        simplification(v, f, reduction=1.0)
    with pytest.raises(ValueError):
        simplification(v, f, reduction=0.2, method="lindstrom_turk")


BUNNY = Path(__file__).resolve().parents[2] / ".." / "shared" / "meshes" / "bunny.obj"


@pytest.mark.skipif(not BUNNY.exists(), reason="reference meshes not found at ../shared/meshes")
def test_bunny_strong_reduction_repaired(valid_mesh):
    # fast-simplification can leave duplicate faces and non-manifold edges on the bunny
    # at 60 %; the repaired output must be edge-manifold.
    import trimesh

    m = trimesh.load(BUNNY, process=False, maintain_order=True)
    v, f = np.asarray(m.vertices), np.asarray(m.faces, dtype=np.int64)
    u, g = simplification(v, f, reduction=0.6, count="vertices")
    _check(v, f, u, g, "vertices", 0.6, valid_mesh)
