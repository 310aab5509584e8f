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


def normalization_frame(vertices: np.ndarray, faces: np.ndarray) -> Frame:
    """The frame of a (smoothed) mesh; see the module docstring."""
    area = face_areas(vertices, faces)
    total = area.sum()
    if not total > 0:
        raise ValueError("mesh has zero surface area")
    bary = vertices[faces].mean(axis=1)
    w = area / total
    centroid = w @ bary
    d = bary - centroid
    cov = (d * w[:, None]).T @ d
    evals, evecs = np.linalg.eigh(cov)
    axes = evecs[:, ::-1].T.copy()  # rows, decreasing variance
    for k in range(2):
        third = w @ (d @ axes[k]) ** 3
        if third < 0:
            axes[k] = -axes[k]
    axes[2] = np.cross(axes[0], axes[1])
    radius = np.sqrt(((vertices - centroid) ** 2).sum(axis=1).max())
    return Frame(centroid=centroid, rotation=axes, scale=1.0 / radius)
