"""Reordering is a permutation: the same triangles, listed differently."""

import numpy as np

from jaxmark.attacks.reordering import reordering


def _canonical_triangles(v, f):
    """Sorted list of triangles as coordinate triples, each rotated cyclically so its
    lexicographically smallest corner comes first (orientation kept)."""
    out = []
    for t in v[f].tolist():
        k = min(range(3), key=lambda i: t[i])
        out.append(tuple(map(tuple, t[k:] + t[:k])))
    return sorted(out)


def test_same_surface(bumpy_sphere, helpers):
    v, f = bumpy_sphere
    u, g = reordering(v, f, seed=3)
    assert u.shape == v.shape and g.shape == f.shape
    np.testing.assert_array_equal(np.sort(u, axis=0), np.sort(v, axis=0))
    assert _canonical_triangles(u, g) == _canonical_triangles(v, f)
    np.testing.assert_allclose(helpers.signed_volume(u, g), helpers.signed_volume(v, f))
    assert not np.array_equal(u, v)
    assert not np.array_equal(np.sort(g, axis=1), np.sort(f, axis=1))


def test_corners_shifted_or_not(small_sphere):
    v, f = small_sphere
    u, g = reordering(v, f, shift_corners=False, seed=3)
    assert _canonical_triangles(u, g) == _canonical_triangles(v, f)
    u2, g2 = reordering(v, f, shift_corners=True, seed=3)
    np.testing.assert_array_equal(u, u2)
    np.testing.assert_array_equal(np.sort(g, axis=1), np.sort(g2, axis=1))
    assert not np.array_equal(g, g2)
