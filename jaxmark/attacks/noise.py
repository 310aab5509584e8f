"""Additive random noise on the vertex positions (connectivity unchanged).

* :func:`uniform_noise`: the paper's attacks B-D (Konstantinides et al. 2009, Section V).
* :func:`liris_noise`: the LIRIS benchmark's noise addition (Wang et al., SMI 2010).
"""

from __future__ import annotations

import numpy as np

from ._mesh import as_arrays, boundary_vertex_mask, surface_centroid

__all__ = ["liris_noise", "uniform_noise"]


def uniform_noise(vertices, faces, *, percent: float, seed: int):
    """Paper noise of ``percent`` %: every vertex moved by a random displacement.

    The paper: "1% noise corresponds to random displacement of all vertices of the 3D
    mesh, with maximum displacement equal to 0.01 times the maximum distance of a point
    of the original 3D mesh from its center of mass". It does not give the distribution;
    here each displacement is drawn independently and uniformly in the ball of radius
    ``R = percent / 100 * max_i |v_i - c|``, with ``c`` the area-weighted centre of mass
    of the surface (the paper's own definition, Section IV-A). So no vertex moves more
    than ``R``, and every direction is equally likely.

    Parameters
    ----------
    vertices : (n, 3) float array; faces : (m, 3) int array (returned unchanged).
    percent : noise level x of "noise x%" (Table I: 0.3, 0.7, 0.9), >= 0.
    seed : seed of ``numpy.random.default_rng``.

    Returns ``(vertices (n, 3), faces (m, 3))``.
    """
    v, f = as_arrays(vertices, faces)
    if percent < 0:
        raise ValueError(f"percent must be >= 0, got {percent}")
    rng = np.random.default_rng(seed)
    if len(v) == 0:
        return v.copy(), f.copy()
    radius = percent / 100.0 * np.linalg.norm(v - surface_centroid(v, f), axis=1).max()
    direction = rng.standard_normal((len(v), 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    length = radius * np.cbrt(rng.uniform(0.0, 1.0, len(v)))
    return v + length[:, None] * direction, f.copy()


def liris_noise(vertices, faces, *, intensity: float, keep_boundary: bool = True, seed: int):
    """LIRIS benchmark noise of ``intensity`` %: independent uniform noise per coordinate.

    Each coordinate of each vertex gets a value uniform in ``[-A, A]`` with ``A =
    intensity / 100 * L`` and ``L`` the mean distance of the vertices to their mean
    (the benchmark's intensities: 0.05, 0.1, 0.3, 0.5 %). Vertices on an open boundary
    are left in place when ``keep_boundary`` (the benchmark keeps them, so that holes do
    not fray); the draw is made for every vertex either way.

    Parameters
    ----------
    vertices : (n, 3) float array; faces : (m, 3) int array (returned unchanged).
    intensity : noise amplitude in percent of the mean vertex distance, >= 0.
    keep_boundary : leave boundary vertices unmoved.
    seed : seed of ``numpy.random.default_rng``.

    Returns ``(vertices (n, 3), faces (m, 3))``.
    """
    v, f = as_arrays(vertices, faces)
    if intensity < 0:
        raise ValueError(f"intensity must be >= 0, got {intensity}")
    rng = np.random.default_rng(seed)
    if len(v) == 0:
        return v.copy(), f.copy()
    amplitude = intensity / 100.0 * np.linalg.norm(v - v.mean(axis=0), axis=1).mean()
    d = rng.uniform(-amplitude, amplitude, (len(v), 3))
    if keep_boundary:
        d[boundary_vertex_mask(f, len(v))] = 0.0
    return v + d, f.copy()
