"""Procedural test meshes the package makes itself (for the demo and the tests).

The shapes are deliberately asymmetric: the normalization's sign rule reads the
third moments of the surface, which vanish on symmetric shapes.
"""

from __future__ import annotations

import numpy as np
import trimesh


def bumpy_blob(subdivisions: int = 5, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """A bumpy, egg-like, anisotropic closed surface: (vertices (n, 3), faces (m, 3)).

    ``subdivisions`` of an icosphere: 4 gives 2,562 vertices, 5 gives 10,242.
    """
    ico = trimesh.creation.icosphere(subdivisions=subdivisions)
    v = np.asarray(ico.vertices, dtype=np.float64).copy()
    rng = np.random.default_rng(seed)
    ph = rng.uniform(0, 2 * np.pi, 3)
    r = (
        1.0
        + 0.08 * np.sin(3 * v[:, 0] + ph[0]) * np.cos(2 * v[:, 1] + ph[1])
        + 0.05 * np.sin(5 * v[:, 2] + ph[2])
        + 0.25 * v[:, 0] ** 3
        + 0.15 * v[:, 1] ** 3
        + 0.1 * v[:, 2] ** 3
    )
    v = v * r[:, None] * np.array([1.6, 1.0, 0.7])
    return v, np.asarray(ico.faces, dtype=np.int64)


def bumpy_torus(n_major: int = 96, n_minor: int = 48) -> tuple[np.ndarray, np.ndarray]:
    """A bumpy, asymmetric torus (genus 1): (vertices (n, 3), faces (m, 3))."""
    t = np.linspace(0, 2 * np.pi, n_major, endpoint=False)
    s = np.linspace(0, 2 * np.pi, n_minor, endpoint=False)
    tt, ss = np.meshgrid(t, s, indexing="ij")
    rr = 0.35 * (1 + 0.15 * np.sin(3 * tt) * np.cos(2 * ss) + 0.3 * np.cos(tt))
    big = 1.0 + 0.2 * np.sin(tt)
    x = (big + rr * np.cos(ss)) * np.cos(tt)
    y = (big + rr * np.cos(ss)) * np.sin(tt) * 0.8
    z = rr * np.sin(ss) + 0.1 * np.cos(tt) ** 3
    v = np.stack([x, y, z], axis=-1).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(n_major), np.arange(n_minor), indexing="ij")
    a = i * n_minor + j
    b = ((i + 1) % n_major) * n_minor + j
    c = ((i + 1) % n_major) * n_minor + (j + 1) % n_minor
    d = i * n_minor + (j + 1) % n_minor
    f = np.concatenate(
        [np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)]
    )
    return v, f.astype(np.int64)
