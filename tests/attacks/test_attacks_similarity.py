"""Similarity transforms preserve shape: distances scale uniformly, orientation is kept."""

import numpy as np
import pytest

from jaxmark.attacks.similarity import (
    axis_angle_matrix,
    liris_similarity,
    random_rotation_matrix,
    random_similarity,
    similarity_transform,
)


def _fit_linear(v, w):
    """Least-squares linear part M of w - mean(w) = (v - mean(v)) M^T."""
    a = v - v.mean(axis=0)
    b = w - w.mean(axis=0)
    m, *_ = np.linalg.lstsq(a, b, rcond=None)
    return m.T


def test_explicit_transform_matches_formula(small_sphere):
    v, f = small_sphere
    r = axis_angle_matrix([0.0, 0.0, 1.0], np.pi / 2)
    np.testing.assert_allclose(r @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], atol=1e-15)
    w, g = similarity_transform(
        v, f, rotation=r, scale=2.0, translation=[1, 2, 3], center=[0, 0, 0]
    )
    np.testing.assert_allclose(w, 2.0 * v @ r.T + [1, 2, 3], atol=1e-13)
    np.testing.assert_array_equal(g, f)
    with pytest.raises(ValueError):
        similarity_transform(v, f, rotation=np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(ValueError):
        similarity_transform(v, f, scale=0.0)


@pytest.mark.parametrize("attack", [random_similarity, liris_similarity])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_shape_preserved(attack, seed, bumpy_sphere, helpers):
    v, f = bumpy_sphere
    w, g = attack(v, f, seed=seed)
    np.testing.assert_array_equal(g, f)
    rng = np.random.default_rng(99)
    i, j = rng.integers(0, len(v), (2, 500))
    keep = i != j
    ratio = np.linalg.norm(w[i] - w[j], axis=1)[keep] / np.linalg.norm(v[i] - v[j], axis=1)[keep]
    s = ratio.mean()
    np.testing.assert_allclose(ratio, s, rtol=1e-10)
    m = _fit_linear(v, w)
    np.testing.assert_allclose(m @ m.T, s**2 * np.eye(3), atol=1e-9 * s**2)
    assert np.linalg.det(m) > 0, "orientation must be proper (no reflection)"
    np.testing.assert_allclose(
        helpers.signed_volume(w, g), s**3 * helpers.signed_volume(v, f), rtol=1e-9
    )


def test_liris_ranges(small_sphere):
    v, f = small_sphere
    c = v.mean(axis=0)
    mean_dist = np.linalg.norm(v - c, axis=1).mean()
    scales = []
    for seed in range(40):
        w, _ = liris_similarity(v, f, seed=seed)
        t = w.mean(axis=0) - c
        assert np.all(np.abs(t) <= 5 * mean_dist + 1e-9)
        s = np.linalg.norm(w[1] - w[0]) / np.linalg.norm(v[1] - v[0])
        assert 0.1 <= s < 10
        scales.append(s)
    assert max(scales) > 3 and min(scales) < 3


def test_liris_components(small_sphere):
    v, f = small_sphere
    c = v.mean(axis=0)
    wt, _ = liris_similarity(v, f, rotation=False, scaling=False, seed=5)
    d = wt - v
    np.testing.assert_allclose(d, np.broadcast_to(d[0], d.shape), atol=1e-12)
    assert np.linalg.norm(d[0]) > 0
    wr, _ = liris_similarity(v, f, translation=False, scaling=False, seed=5)
    np.testing.assert_allclose(np.linalg.norm(wr - c, axis=1), np.linalg.norm(v - c, axis=1))
    assert not np.allclose(wr, v)
    ws, _ = liris_similarity(v, f, translation=False, rotation=False, seed=5)
    s = np.linalg.norm(ws[0] - c) / np.linalg.norm(v[0] - c)
    np.testing.assert_allclose(ws - c, s * (v - c), atol=1e-12)
    # The full transform composes the same three draws.
    w, _ = liris_similarity(v, f, seed=5)
    np.testing.assert_allclose(w - w.mean(axis=0), s * (wr - c), atol=1e-10)


def test_random_rotation_is_haar_like():
    rng = np.random.default_rng(0)
    rs = np.array([random_rotation_matrix(rng) for _ in range(3000)])
    np.testing.assert_allclose(
        np.einsum("nij,nkj->nik", rs, rs), np.broadcast_to(np.eye(3), rs.shape), atol=1e-12
    )
    assert np.allclose(np.linalg.det(rs), 1.0)
    # Haar measure on SO(3): E[R] = 0 and E[trace R] = 0 (angle density (1 - cos) / pi).
    assert np.abs(rs.mean(axis=0)).max() < 0.05
    assert abs(np.trace(rs, axis1=1, axis2=2).mean()) < 0.1
