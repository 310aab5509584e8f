"""The normalization frame (Section IV.A): translation, rotation, uniform scale.

Computed from the SMOOTHED copy and applied to both copies:

* translation: the area-weighted centroid of the faces' barycentres;
* rotation: PCA of the area-weighted face barycentres, axes sorted by
  decreasing variance; each axis's sign is fixed by the sign of the
  area-weighted third moment of the barycentres along it (a deterministic rule
  that a rotation or reflection of the input cannot flip), and the third axis
  is e1 x e2 so that the frame is a proper rotation;
* scale: the largest distance of a smoothed vertex from the centroid becomes 1.

A point x maps to ``scale * R @ (x - centroid)``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from jaxmark.mesh.geometry import face_areas


class Frame(NamedTuple):
    """centroid (3,), rotation (3, 3) with rows the axes, scale (scalar)."""

    centroid: np.ndarray
    rotation: np.ndarray
    scale: float

    def apply(self, x: np.ndarray) -> np.ndarray:
        """World (n, 3) -> normalized (n, 3)."""
        return self.scale * (x - self.centroid) @ self.rotation.T

    def invert(self, y: np.ndarray) -> np.ndarray:
        """Normalized (n, 3) -> world (n, 3)."""
        return (y / self.scale) @ self.rotation + self.centroid


def frame_parts(xp, vertices, corners, area):
    """The frame's centroid (3,), rotation (3, 3) and scale of a mesh with face corners
    ``corners`` = ``vertices[faces]`` (m, 3, 3) and face areas ``area`` (m,), written
    once for numpy and JAX: ``xp`` is ``numpy`` or ``jax.numpy``.

    :func:`normalization_frame` calls it with numpy; the tuner's differentiable frame
    (:func:`jaxmark.tune.analysis.jax_frame`) with ``jax.numpy``. The third-moment
    signs are products with a constant +-1 (no derivative), and PCA needs distinct
    eigenvalues for its derivative, as the frame needs them to be stable at all.
    """
    w = area / xp.sum(area)
    bary = xp.mean(corners, axis=1)
    centroid = w @ bary
    d = bary - centroid
    cov = (d * w[:, None]).T @ d
    _, evecs = xp.linalg.eigh(cov)
    axes = evecs[:, ::-1].T  # rows, decreasing variance
    rows = [axes[k] * xp.where(w @ (d @ axes[k]) ** 3 < 0, -1.0, 1.0) for k in range(2)]
    rows.append(xp.cross(rows[0], rows[1]))
    radius = xp.sqrt(xp.max(xp.sum((vertices - centroid) ** 2, axis=1)))
    return centroid, xp.stack(rows), 1.0 / radius


def normalization_frame(vertices: np.ndarray, faces: np.ndarray) -> Frame:
    """The frame of a (smoothed) mesh; see the module docstring."""
    area = face_areas(vertices, faces)
    if not area.sum() > 0:
        raise ValueError("mesh has zero surface area")
    centroid, rotation, scale = frame_parts(np, vertices, vertices[faces], area)
    return Frame(centroid=centroid, rotation=rotation, scale=scale)
