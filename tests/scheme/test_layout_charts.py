"""Ray-cast patch centres and heat-geodesic charts."""

import numpy as np
import pytest
import trimesh

from jaxmark.mesh.geodesics import HeatGeodesics
from jaxmark.mesh.geometry import face_normals_areas
from jaxmark.scheme.charts import build_chart
from jaxmark.scheme.layout import RayCaster


@pytest.fixture(scope="module")
def sphere():
    s = trimesh.creation.icosphere(subdivisions=5)
    return np.asarray(s.vertices, float), np.asarray(s.faces, np.int64)


def test_ray_hits_sphere_at_unit_distance(sphere):
    v, f = sphere
    rc = RayCaster(v, f)
    rng = np.random.default_rng(0)
    for d in rng.normal(size=(20, 3)):
        d /= np.linalg.norm(d)
        face, bary, t = rc.first_hit(d)
        assert bary.sum() == pytest.approx(1.0) and np.all(bary >= 0)
        p = bary @ v[f[face]]
        np.testing.assert_allclose(p, t * d, atol=1e-12)
        assert 0.99 < t <= 1.0 + 1e-12


def test_ray_misses_when_mesh_is_behind(sphere):
    v, f = sphere
    rc = RayCaster(v + np.array([3.0, 0, 0]), f)
    assert rc.first_hit(np.array([-1.0, 0, 0])) is None
    assert rc.first_hit(np.array([1.0, 0, 0])) is not None


def _chart(sphere, radius, d=(0.3, -0.2, 0.93)):
    v, f = sphere
    d = np.asarray(d) / np.linalg.norm(d)
    normals, areas = face_normals_areas(v, f)
    face, bary, _ = RayCaster(v, f).first_hit(d)
    geo = HeatGeodesics(v, f)
    ref = np.array([1.0, 0, 0])  # a reference point on the unit sphere
    return build_chart(v, f, normals, areas, geo, face, bary, radius, ref, 0.05), d


def test_chart_on_sphere_is_azimuthal_equidistant(sphere):
    v, f = sphere
    chart, d = _chart(sphere, 0.8)
    assert chart is not None
    verts = np.unique(f[chart.faces])
    exact = np.arccos(np.clip(v[verts] @ d, -1, 1))  # great-circle distance on the unit sphere
    inner = exact < 0.8
    # Heat-method distance: within 2% of the largest distance (docs/measurements.md).
    assert np.max(np.abs(chart.l[verts][inner] - exact[inner])) < 0.02 * 0.8
    np.testing.assert_allclose(np.hypot(*chart.xy[verts].T), chart.l[verts], atol=1e-12)
    # Parameter-plane faces keep their orientation (injective chart).
    p = chart.xy[f[chart.faces]]
    e1, e2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    a = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    assert np.all(a > 0)


def test_chart_that_wraps_past_the_antipode_is_rejected(sphere):
    # Past the antipode (l > pi) the azimuthal map reverses orientation: a fold.
    chart, _ = _chart(sphere, 3.3)
    assert chart is None
