"""Cropping removes the requested share of the surface area (within 2 %)."""

import numpy as np
import pytest

from jaxmark.attacks._mesh import face_areas
from jaxmark.attacks.cropping import cropping


def _triangle_keys(v, f):
    return {tuple(sorted(map(tuple, v[t].tolist()))) for t in f}


@pytest.mark.parametrize("fraction", [0.1, 0.3, 0.5])
@pytest.mark.parametrize("mesh", ["bumpy_sphere", "torus", "open_cap"])
@pytest.mark.parametrize("seed", [0, 1])
def test_area_share(fraction, mesh, seed, request, valid_mesh):
    v, f = request.getfixturevalue(mesh)
    u, g = cropping(v, f, fraction=fraction, seed=seed)
    valid_mesh(u, g, no_unreferenced=True)
    removed = 1 - face_areas(u, g).sum() / face_areas(v, f).sum()
    assert abs(removed - fraction) < 0.02
    # The kept faces are original faces, and the kept vertices original vertices.
    assert _triangle_keys(u, g) <= _triangle_keys(v, f)
    assert {tuple(p) for p in u.tolist()} <= {tuple(p) for p in v.tolist()}


def test_cut_is_planar(bumpy_sphere):
    # The plane's normal is the first draw of default_rng(seed): every removed face's
    # centroid lies above every kept one along it.
    v, f = bumpy_sphere
    u, g = cropping(v, f, fraction=0.3, seed=7)
    normal = np.random.default_rng(7).standard_normal(3)
    kept = _triangle_keys(u, g)
    is_kept = np.array([tuple(sorted(map(tuple, v[t].tolist()))) in kept for t in f])
    h = v[f].mean(axis=1) @ normal
    assert h[~is_kept].min() >= h[is_kept].max()


def test_zero_fraction_and_validation(small_sphere):
    v, f = small_sphere
    u, g = cropping(v, f, fraction=0.0, seed=1)
    np.testing.assert_array_equal(u, v)
    np.testing.assert_array_equal(g, f)
    with pytest.raises(ValueError):
        cropping(v, f, fraction=1.0, seed=1)
