"""Uniform coordinate quantization over the bounding box (LIRIS benchmark, Wang et al.,
SMI 2010: 11, 10, 9, 8 and 7 bits)."""

from __future__ import annotations

import numpy as np

from ._mesh import as_arrays

__all__ = ["quantization", "quantization_grid"]


def quantization_grid(vertices: np.ndarray, bits: int) -> tuple[np.ndarray, np.ndarray]:
    """Grid origin ``(3,)`` and step ``(3,)``: ``2**bits`` levels per axis spanning the
    axis-aligned bounding box, both ends included (step = extent / (2**bits - 1); an
    axis of zero extent gets step 1 and a single level)."""
    lo = vertices.min(axis=0)
    extent = vertices.max(axis=0) - lo
    step = np.where(extent > 0, extent / (2**bits - 1), 1.0)
    return lo, step


def quantization(vertices, faces, *, bits: int, seed: int | None = None):
    """Round each coordinate to the nearest of ``2**bits`` evenly spaced values per axis.

    The grid spans the mesh's own bounding box (:func:`quantization_grid`), so the box is
    preserved and every coordinate moves by at most half a step. Connectivity is kept as
    it is: at low bit depths distinct vertices can land on the same grid point and faces
    can become geometrically flat (zero area) though never combinatorially degenerate.
    The benchmark's exact rounding convention (cell centres or cell ends) is not
    documented in the paper; this is the "both ends on the grid" one.

    Parameters
    ----------
    vertices : (n, 3) float array; faces : (m, 3) int array (returned unchanged).
    bits : bits per coordinate, 1 <= bits <= 52.
    seed : ignored (deterministic attack).

    Returns ``(vertices (n, 3), faces (m, 3))``.
    """
    v, f = as_arrays(vertices, faces)
    if not 1 <= int(bits) <= 52:
        raise ValueError(f"bits must lie in [1, 52], got {bits}")
    if len(v) == 0:
        return v.copy(), f.copy()
    lo, step = quantization_grid(v, int(bits))
    q = np.clip(np.rint((v - lo) / step), 0, 2 ** int(bits) - 1)
    return lo + q * step, f.copy()
