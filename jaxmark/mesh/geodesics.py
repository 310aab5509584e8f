"""Geodesic distance by libigl's heat method (Crane, Weischedel, Wardetzky 2013).

``HeatGeodesics(V, F, t)`` runs ``igl.heat_geodesics_precompute`` once per mesh
(factorizing the heat and Poisson systems) with heat time t (libigl's default,
the squared mean edge length, when t is None); ``distance(source)`` is then one
``igl.heat_geodesics_solve`` per source vertex. The heat method's distance at
its own source is not 0 (about +-2e-4 on the unit-radius meshes; ``docs/measurements.md``);
it is subtracted.
The mesh must have no unreferenced vertices (libigl's precompute fails).
"""

from __future__ import annotations

import igl
import numpy as np


class HeatGeodesics:
    """Prefactored heat-method distances on one mesh (V (n, 3), F (m, 3))."""

    def __init__(self, vertices: np.ndarray, faces: np.ndarray, t: float | None = None):
        v = np.ascontiguousarray(vertices, dtype=np.float64)
        f = np.ascontiguousarray(faces, dtype=np.int64)
        # libigl's precompute fails on rare meshes for a reason of floating point, not
        # of shape: a noisy, smoothed 2.5k-vertex blob failed at every heat time tried
        # and succeeded scaled by 1 + 1e-7, 10 or 0.1. The distance is homogeneous of
        # degree 1 in scale (with t scaled by its square), so a failed precompute is
        # retried at a scale 2^-20 away and the distances divided by it.
        error = None
        for scale in (1.0, 1.0 + 2.0**-20, 1.0 - 2.0**-20):
            self._data = igl.HeatGeodesicsData()
            try:
                if t is None:
                    igl.heat_geodesics_precompute(v * scale, f, self._data)
                else:
                    igl.heat_geodesics_precompute(v * scale, f, float(t) * scale**2, self._data)
            except Exception as exc:  # libigl raises a bare RuntimeError
                error = exc
                continue
            self._scale = scale
            break
        else:
            raise ValueError(f"heat-geodesic precomputation failed on this mesh: {error}")
        self.n_vertices = len(v)
        self._cache: dict[int, np.ndarray] = {}

    def distance(self, source: int) -> np.ndarray:
        """Geodesic distance (n,) from one vertex, zero at the source."""
        source = int(source)
        d = self._cache.get(source)
        if d is None:
            d = igl.heat_geodesics_solve(self._data, np.array([source], dtype=np.int64))
            d = d - d[source]
            if self._scale != 1.0:
                d = d / self._scale
            self._cache[source] = d
        return d

    def distance_from_point(self, face_vertices: np.ndarray, bary: np.ndarray) -> np.ndarray:
        """Distance (n,) from a point inside a face, as the barycentric blend of the
        distances from the face's three vertices. Continuous as the point crosses
        an edge, so the patch layout never jumps when the point moves."""
        return sum(b * self.distance(v) for v, b in zip(face_vertices, bary, strict=True))
