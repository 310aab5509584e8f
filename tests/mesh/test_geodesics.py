"""Heat-method geodesics (libigl) and their retry when libigl's precompute fails."""

import igl
import numpy as np
import pytest

import jaxmark
from jaxmark.mesh import geodesics
from jaxmark.mesh.geodesics import HeatGeodesics


def test_failed_precompute_is_retried_at_a_nearby_scale(monkeypatch):
    """libigl's precompute fails on rare meshes (a noisy, smoothed blob) for a reason
    of floating point; the retry at scale 1 + 2^-20 gives the same distances to
    rounding, and two failures in a row more are an error naming the mesh."""
    v, f = jaxmark.bumpy_blob(subdivisions=3)
    plain = HeatGeodesics(v, f).distance(5)
    real = igl.heat_geodesics_precompute
    calls = []

    def flaky(*args):
        calls.append(args[0])
        if len(calls) == 1:
            raise RuntimeError("heat_geodesics: Precomputation failed.")
        return real(*args)

    monkeypatch.setattr(geodesics.igl, "heat_geodesics_precompute", flaky)
    retried = HeatGeodesics(v, f).distance(5)
    assert len(calls) == 2 and not np.array_equal(calls[1], v)  # retried, scaled
    np.testing.assert_allclose(retried, plain, rtol=1e-9, atol=1e-12 * plain.max())
    assert np.abs(retried - plain).max() > 0  # a real second factorization

    def broken(*args):
        raise RuntimeError("heat_geodesics: Precomputation failed.")

    monkeypatch.setattr(geodesics.igl, "heat_geodesics_precompute", broken)
    with pytest.raises(ValueError, match="heat-geodesic precomputation failed"):
        HeatGeodesics(v, f)
