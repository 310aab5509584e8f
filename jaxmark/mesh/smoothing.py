"""Intensive smoothing of the analysis copy (Section IV.A, eq. 23).

The operator depends on the connectivity only (uniform "umbrella" weights
w_ij = 1 / deg(j), eq. 23), never on the geometry: a prototype found that
geometry-dependent (cotangent) weights made the parameterisation unstable
under 0.3% noise (7% coefficient change, against 1.6% with uniform weights).
Because the weights are fixed, smoothing is a fixed LINEAR map of the vertex
positions, built once per connectivity (:class:`Smoother`) and applied many
times; in the embedding loop the map is the same at every iteration.

Two filters are offered:

``"implicit"`` (default)
    One backward-Euler step of the umbrella flow of size ``t``:
    ``(D + t (D - A)) Y = D X``, prefactored (sparse LU of an SPD matrix).
    Attenuates graph frequency k by 1 / (1 + t k): a strong low-pass.
``"taubin"``
    ``iterations`` passes of Taubin's lambda|mu filter (lambda = 0.6,
    pass band k_PB = 0.1), which keeps the low frequencies and the volume.
``"geometric"``
    One backward-Euler step ``(M + t K) Y = M X`` with M the barycentric vertex
    areas of the current geometry, K the graph Laplacian with every edge given
    the cotangent weight of an equilateral pair (1/sqrt 3), t = strength * area:
    noise-stable weights at a geometric (resolution-independent) scale. Under
    midpoint subdivision of the fandisk it keeps the patch layout (frame
    change 4e-4, same patches) where the default changes the scale by 12% and
    moves every patch; but the remaining chart shift (~1% of L_M) still takes
    D_L to chance, and after 0.3% noise D_L was 0.68-0.69 against 0.77.
``"cotan"``
    One backward-Euler step of the cotangent (Laplace-Beltrami) flow,
    ``(M - t L) Y = M X`` with t = strength * total area, rebuilt from the
    geometry at every call. Measured worse: on the fandisk (K = 7, c = 0.01,
    strength 0.005) D_L after 0.3% noise was 0.59 against 0.76 with the default,
    after 2 Taubin iterations 0.55 against 0.85.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from jaxmark.mesh.geometry import adjacency, vertex_areas

METHODS = ("geometric", "implicit", "taubin", "cotan")


@dataclass(frozen=True)
class SmoothingParams:
    """How the analysis copy is smoothed.

    Attributes:
        method: "implicit" or "taubin".
        strength: the time step t of the implicit filter.
        iterations: Taubin passes.
        lam, k_pb: Taubin's lambda and pass band.
    """

    method: str = "implicit"
    strength: float = 200.0
    iterations: int = 100
    lam: float = 0.6
    k_pb: float = 0.1

    def __post_init__(self):
        if self.method not in METHODS:
            raise ValueError(f"smoothing method must be one of {METHODS}, not {self.method!r}")
        if not self.strength > 0 or self.iterations < 0:
            raise ValueError("smoothing strength must be > 0 and iterations >= 0")


class Smoother:
    """A fixed linear smoothing operator for one connectivity.

    ``Smoother(n_vertices, faces, params)(X)`` returns the smoothed (n, 3) positions.
    """

    def __init__(self, n_vertices: int, faces: np.ndarray, params: SmoothingParams):
        self.params = params
        a = adjacency(n_vertices, faces)
        deg = np.asarray(a.sum(axis=1)).ravel()
        if np.any(deg == 0):
            raise ValueError("mesh has isolated vertices; remove unreferenced vertices first")
        self._deg = deg
        self._faces = np.asarray(faces, dtype=np.int64)
        if params.method == "geometric":
            # Every edge gets the cotangent weight of an equilateral triangle pair.
            self._stiff = (sp.diags(deg) - a).tocsc() / np.sqrt(3.0)
        elif params.method == "cotan":
            pass
        elif params.method == "implicit":
            d = sp.diags(deg)
            system = (d + params.strength * (d - a)).tocsc()
            self._lu = spla.splu(system)
        else:
            self._walk = (sp.diags(1.0 / deg) @ a).tocsr()

    def __call__(self, x: np.ndarray) -> np.ndarray:
        p = self.params
        if p.method == "geometric":
            v = np.asarray(x, dtype=np.float64)
            mass = sp.diags(vertex_areas(v, self._faces))
            t = p.strength * mass.diagonal().sum()
            return spla.splu((mass + t * self._stiff).tocsc()).solve(mass @ v)
        if p.method == "cotan":
            import igl

            v = np.ascontiguousarray(x, dtype=np.float64)
            lap = igl.cotmatrix(v, self._faces)
            mass = igl.massmatrix(v, self._faces, igl.MASSMATRIX_TYPE_VORONOI)
            t = p.strength * mass.diagonal().sum()
            return spla.splu((mass - t * lap).tocsc()).solve(mass @ v)
        if p.method == "implicit":
            return self._lu.solve(self._deg[:, None] * x)
        mu = 1.0 / (p.k_pb - 1.0 / p.lam)
        y = np.array(x, dtype=np.float64, copy=True)
        for _ in range(p.iterations):
            y = y + p.lam * (self._walk @ y - y)
            y = y + mu * (self._walk @ y - y)
        return y
