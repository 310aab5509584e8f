"""Intensive smoothing of the analysis copy (Section IV.A, eq. 23).

The default operators depend on the connectivity only (uniform "umbrella" weights
w_ij = 1 / deg(j), eq. 23), never on the geometry, so that smoothing is a fixed
LINEAR map of the vertex positions, built once per connectivity (:class:`Smoother`)
and applied many times; in the embedding loop the map is the same at every
iteration. Geometry-dependent weights were measured less stable under noise
(``docs/measurements.md``).

Four filters (``SmoothingParams.method``):

``"implicit"`` (default)
    One backward-Euler step of the umbrella flow of size ``t = strength``:
    ``(D + t (D - A)) Y = D X``, prefactored (sparse LU of an SPD matrix).
    Attenuates graph frequency k by 1 / (1 + t k): a strong low-pass.
``"taubin"``
    ``iterations`` passes of Taubin's lambda|mu filter (lambda = ``lam``, pass band
    ``k_pb``), which keeps the low frequencies and the volume; linear, fixed.
``"geometric"``
    One backward-Euler step ``(M + t K) Y = M X`` with M the barycentric vertex
    areas of the current geometry, K the graph Laplacian with every edge given
    the cotangent weight of an equilateral pair (1/sqrt 3), t = strength * area:
    noise-stable weights at a geometric (resolution-independent) scale. Depends on
    the geometry (rebuilt at every call).
``"cotan"``
    One backward-Euler step of the cotangent (Laplace-Beltrami) flow,
    ``(M - t L) Y = M X`` with t = strength * total area, rebuilt from the
    geometry at every call.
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
        method: one of :data:`METHODS`, "implicit" (default), "taubin", "geometric"
            or "cotan" (see the module docstring).
        strength: the time step: t itself for "implicit"; t in units of the
            mesh's total area for "geometric" and "cotan"; unused by "taubin".
        iterations: Taubin passes ("taubin" only).
        lam, k_pb: Taubin's lambda and pass band ("taubin" only).
    """

    method: str = "implicit"
    strength: float = 200.0
    iterations: int = 100
    lam: float = 0.6
    k_pb: float = 0.1

    @property
    def mu(self) -> float:
        """Taubin's mu, from lambda and the pass band: 1 / (k_PB - 1 / lambda)."""
        return taubin_mu(self.lam, self.k_pb)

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
        self._system = self._walk = None
        if params.method == "geometric":
            # Every edge gets the cotangent weight of an equilateral triangle pair.
            self._stiff = (sp.diags(deg) - a).tocsc() / np.sqrt(3.0)
        elif params.method == "cotan":
            pass
        elif params.method == "implicit":
            d = sp.diags(deg)
            self._system = (d + params.strength * (d - a)).tocsc()
            self._lu = spla.splu(self._system)
        else:
            self._walk = (sp.diags(1.0 / deg) @ a).tocsr()

    @property
    def degrees(self) -> np.ndarray:
        """The vertex degrees (n,), the diagonal D of the umbrella operator."""
        return self._deg

    @property
    def faces(self) -> np.ndarray:
        """The connectivity (m, 3) the operator was built for."""
        return self._faces

    @property
    def system(self):
        """The implicit filter's sparse matrix D + t (D - A) (None for other methods)."""
        return self._system

    @property
    def walk(self):
        """Taubin's umbrella walk D^-1 A, sparse (None for other methods)."""
        return self._walk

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
        y = np.array(x, dtype=np.float64, copy=True)
        for _ in range(p.iterations):
            y = taubin_pass(self._walk, y, p.lam, p.mu)
        return y


def taubin_mu(lambda_: float = 0.6, k_pb: float = 0.1) -> float:
    """Taubin's negative factor: ``1 / lambda + 1 / mu = k_PB``, so ``mu = 1 / (k_PB -
    1 / lambda)`` (-0.6383 for the paper's lambda = 0.6, k_PB = 0.1); the analysis'
    smoother and the Taubin attacks (:mod:`jaxmark.attacks.smoothing`) both use it."""
    return 1.0 / (k_pb - 1.0 / lambda_)


def taubin_pass(walk, y, lam, mu):
    """One lambda|mu pass of Taubin's filter with the umbrella walk ``walk`` (a scipy or
    JAX sparse matrix, applied by ``@``): numpy for :class:`Smoother`, JAX for the
    tuner's :class:`~jaxmark.tune.analysis.JaxSmoother`."""
    y = y + lam * (walk @ y - y)
    return y + mu * (walk @ y - y)
