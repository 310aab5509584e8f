"""End to end on a procedural mesh: embed, blind detection, invariances, reproducibility."""

import numpy as np
import pytest

import jaxmark
from jaxmark import Mesh, Params, detect, embed, load_mesh, save_mesh
from jaxmark.mesh.procedural import bumpy_blob

PARAMS = Params(n_patches=3, n_high=8)
KEY = "test key"


@pytest.fixture(scope="module")
def original():
    v, f = bumpy_blob(4)
    # One unreferenced vertex: kept and left untouched.
    v = np.vstack([v, [[5.0, 5.0, 5.0]]])
    return Mesh(vertices=v, faces=f)


@pytest.fixture(scope="module")
def marked(original):
    return embed(original, KEY, PARAMS, return_trace=True)


def test_right_key_detects_after_embedding(marked):
    mesh, trace = marked
    det = detect(mesh, KEY, PARAMS)
    assert det.watermarked
    assert det.d_low >= 0.99 and det.d_high >= 0.99
    assert det.log10_pfa_low < -5
    assert det.d_low >= det.threshold_low > 0.5
    assert det.n_patches == 3 and det.n_low > 10
    # The embedder's last figure is the detector's figure on the returned mesh.
    assert det.d_low == pytest.approx(max(trace.d_low), abs=1e-12)


def test_unmarked_and_wrong_key_are_not_detected(original, marked):
    assert not detect(original, KEY, PARAMS).watermarked
    wrong = [detect(marked[0], f"wrong {i}", PARAMS) for i in range(3)]
    assert not any(d.watermarked for d in wrong)
    # The verdict and the stated threshold agree.
    assert all((d.d_low >= d.threshold_low) == d.watermarked for d in wrong)
    assert all(0.2 < d.d_low < 0.8 for d in wrong)


def test_embedding_keeps_faces_order_and_unreferenced_vertices(original, marked):
    mesh = marked[0]
    np.testing.assert_array_equal(mesh.faces, original.faces)
    assert mesh.n_vertices == original.n_vertices
    np.testing.assert_array_equal(mesh.vertices[-1], original.vertices[-1])
    moved = np.linalg.norm(mesh.vertices - original.vertices, axis=1)
    diag = np.linalg.norm(original.vertices[:-1].max(0) - original.vertices[:-1].min(0))
    assert 0 < np.sqrt(np.mean(moved**2)) < 1e-3 * diag


def test_detection_is_invariant_to_similarity(marked, random_rotation):
    mesh = marked[0]
    d0 = detect(mesh, KEY, PARAMS).d_low
    r = random_rotation(7)
    v = 3.7 * mesh.vertices @ r.T + np.array([10.0, -4.0, 2.0])
    d1 = detect(Mesh(vertices=v, faces=mesh.faces), KEY, PARAMS).d_low
    assert abs(d1 - d0) < 0.005


def test_embedding_is_bit_reproducible(original, marked):
    again = embed(original, KEY, PARAMS)
    np.testing.assert_array_equal(again.vertices, marked[0].vertices)


def test_low_band_only_embedding_is_detected_and_moves_the_mesh_less(original, marked):
    """Params(high_band=False) aims at the low band only: the detector still finds the
    mark on D_L, D_H is not embedded, and the same key moves the surface less."""
    from jaxmark import metrics

    p = PARAMS.replace(high_band=False)
    low, _ = embed(original, KEY, p, return_trace=True)
    det = detect(low, KEY, p)
    assert det.watermarked and det.d_low >= 0.99
    assert det.d_high < 0.9  # the high band was left where the low band's moves put it
    # Detection does not depend on the option: the same figures with the defaults.
    assert detect(low, KEY, PARAMS).d_low == det.d_low
    v0, f = np.asarray(original.vertices), np.asarray(original.faces)
    both = metrics.mrms(v0, f, np.asarray(marked[0].vertices), f, n_samples=20_000, seed=0)
    only = metrics.mrms(v0, f, np.asarray(low.vertices), f, n_samples=20_000, seed=0)
    assert only < both
    again = embed(original, KEY, p)
    np.testing.assert_array_equal(np.asarray(again.vertices), np.asarray(low.vertices))


def test_detection_survives_a_file_round_trip(tmp_path, marked):
    path = tmp_path / "marked.ply"
    save_mesh(marked[0], path)
    a = detect(marked[0], KEY, PARAMS)
    b = detect(load_mesh(path), KEY, PARAMS)
    assert b.d_low == a.d_low  # float64 PLY: bit-exact


def test_bad_inputs_have_one_line_errors():
    v, f = bumpy_blob(1)
    with pytest.raises(ValueError, match="needs at least 200") as e:
        embed(Mesh(vertices=v, faces=f), KEY, PARAMS)
    assert "\n" not in str(e.value)
    with pytest.raises(ValueError, match="strength"):
        Params(strength=1.5)
    with pytest.raises(TypeError):
        detect("not a mesh", KEY, PARAMS)
    with pytest.raises(ValueError, match="empty"):
        jaxmark.derive_key("")


def test_analyzer_cache_is_keyed_by_connectivity_and_params(original, marked):
    from jaxmark.scheme import watermark as wm
    from jaxmark.scheme.analysis import Analyzer

    mesh, _ = marked
    a1 = wm.analyzer_for(mesh.n_vertices, mesh.faces, PARAMS)
    assert wm.analyzer_for(original.n_vertices, np.array(original.faces), PARAMS) is a1
    assert wm.analyzer_for(mesh.n_vertices, mesh.faces, Params(n_patches=3, n_high=7)) is not a1
    flipped = np.array(mesh.faces)[:, [0, 2, 1]]
    assert wm.analyzer_for(mesh.n_vertices, flipped, PARAMS) is not a1
    # A cached analyzer gives bit-identical coefficients to a fresh one.
    x = np.array(mesh.vertices[a1.vertices])
    streams = jaxmark.key_streams(KEY)
    fresh = Analyzer(mesh.n_vertices, np.asarray(mesh.faces), PARAMS).analyze(x, streams)
    cached = a1.analyze(x, streams)
    assert np.array_equal(fresh.coeffs, cached.coeffs)
    assert np.array_equal(fresh.patch_ids, cached.patch_ids)


def test_failed_geodesic_precomputation_is_a_patch_error(marked, monkeypatch):
    """An attacked mesh on which libigl's heat precomputation fails gets a PatchError
    (no patch placed), which detection and the harness treat as a miss."""
    from jaxmark.scheme import analysis

    def failing(*args, **kwargs):
        raise ValueError("heat-geodesic precomputation failed on this mesh: test")

    monkeypatch.setattr(analysis, "HeatGeodesics", failing)
    with pytest.raises(jaxmark.PatchError, match="no patch can be placed: heat-geodesic"):
        detect(marked[0], KEY, PARAMS)
