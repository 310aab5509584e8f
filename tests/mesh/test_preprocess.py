"""Hole filling, smoothing and the normalization frame."""

import numpy as np
import pytest
import trimesh

from jaxmark.mesh.frame import normalization_frame
from jaxmark.mesh.geometry import boundary_loops, face_areas, vertex_areas
from jaxmark.mesh.holes import fill_holes
from jaxmark.mesh.procedural import bumpy_blob, bumpy_torus
from jaxmark.mesh.smoothing import Smoother, SmoothingParams


def test_fill_holes_closes_and_lifts_by_loop_means():
    v, f = bumpy_blob(3)
    far = int(np.argmin(v @ v[0]))
    keep = ~np.isin(f, [0, far]).any(axis=1)  # two one-ring holes
    f_open = f[keep]
    loops = boundary_loops(f_open)
    assert len(loops) == 2
    fill = fill_holes(len(v), f_open)
    assert boundary_loops(fill.faces) == []
    assert fill.n_vertices == len(v) + 2
    lifted = fill.lift @ v
    np.testing.assert_array_equal(lifted[: len(v)], v)
    for k, loop in enumerate(loops):
        np.testing.assert_allclose(lifted[len(v) + k], v[loop].mean(axis=0), atol=1e-15)
    # The filled surface is consistently oriented: every interior edge used once each way.
    e = np.concatenate([fill.faces[:, [0, 1]], fill.faces[:, [1, 2]], fill.faces[:, [2, 0]]])
    assert len({tuple(x) for x in e}) == len(e)


@pytest.mark.parametrize("method", ["implicit", "taubin"])
def test_smoothing_is_linear_and_reduces_roughness(method):
    v, f = bumpy_blob(4)
    rng = np.random.default_rng(0)
    noisy = v + 0.01 * rng.normal(size=v.shape)
    sm = Smoother(len(v), f, SmoothingParams(method=method, strength=50.0, iterations=20))

    def roughness(x):
        a = trimesh.Trimesh(x, f, process=False)
        return np.abs(trimesh.smoothing.laplacian_calculation(a) @ x - x).mean()

    y = sm(noisy)
    assert roughness(y) < 0.3 * roughness(noisy)
    z = rng.normal(size=v.shape)
    np.testing.assert_allclose(sm(2.0 * noisy + z), 2.0 * y + sm(z), atol=1e-10)


def test_smoothing_rejects_bad_params():
    with pytest.raises(ValueError, match="smoothing method"):
        SmoothingParams(method="median")


def test_frame_is_invariant_to_similarity_transforms(random_rotation):
    v, f = bumpy_torus(48, 24)
    fr = normalization_frame(v, f)
    y0 = fr.apply(v)
    for seed in range(3):
        r = random_rotation(seed)
        s = 0.3 + 2 * seed
        w = s * v @ r.T + np.array([1.0, -2.0, 0.5]) * seed
        y = normalization_frame(w, f).apply(w)
        np.testing.assert_allclose(y, y0, atol=1e-10)


def test_frame_properties():
    v, f = bumpy_blob(4)
    fr = normalization_frame(v, f)
    y = fr.apply(v)
    np.testing.assert_allclose(fr.rotation @ fr.rotation.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(fr.rotation) == pytest.approx(1.0)
    assert np.sqrt((y**2).sum(1)).max() == pytest.approx(1.0)
    a = face_areas(y, f)
    bary = y[f].mean(1)
    np.testing.assert_allclose(a @ bary / a.sum(), 0, atol=1e-12)
    np.testing.assert_allclose(fr.invert(y), v, atol=1e-12)
    assert vertex_areas(y, f).sum() == pytest.approx(a.sum())


def test_sorted_member_is_isin():
    from jaxmark.mesh.geometry import sorted_member

    rng = np.random.default_rng(7)
    for _ in range(100):
        a = rng.integers(-30, 30, rng.integers(0, 50))
        b = rng.integers(-30, 30, rng.integers(0, 50))
        np.testing.assert_array_equal(sorted_member(a, b), np.isin(a, b))
    big = rng.integers(0, 1 << 40, 1000)
    np.testing.assert_array_equal(sorted_member(big, big[::2]), np.isin(big, big[::2]))
