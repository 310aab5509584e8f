"""What every zoo shape shares: argument checks, a gentle warp of space, outward orientation.

The warp bends each shape a little in all three directions, so that no shape has a mirror
or rotational symmetry (the normalization's sign rule reads the surface's third
moments); :func:`orient` makes every mesh's triangles face outward.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

__all__ = ["MeshArrays", "SQ3", "TAU", "check_args", "orient", "warp_space"]


MeshArrays = tuple[np.ndarray, np.ndarray]
TAU = 2.0 * np.pi
SQ3 = np.sqrt(3.0)


# ----------------------------------------------------------------------------- helpers


def check_args(n: int, jitter: float, minimum: int = 50) -> None:
    if int(n) < minimum:
        raise ValueError(f"n (the approximate vertex count) must be at least {minimum}, got {n}")
    if not 0.0 <= jitter < 0.5:
        raise ValueError(f"jitter must lie in [0, 0.5), got {jitter}")


def warp_space(p: np.ndarray, c: tuple[float, ...]) -> np.ndarray:
    """A smooth near-identity quadratic map of space (orientation preserving for small c).

    It bends every shape a little in all three directions, which gives third moments
    along all the principal axes.
    """
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    return np.stack(
        [
            x + c[0] * y * y + c[1] * z * z + c[2] * y * z,
            y + c[3] * x * x + c[4] * z * z + c[5] * x * z,
            z + c[6] * x * x + c[7] * y * y + c[8] * x * y,
        ],
        axis=-1,
    )


def _face_normals(v: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Area-weighted face normals (twice the area times the unit normal)."""
    return np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])


def orient(
    v: np.ndarray, f: np.ndarray, outward: Callable[[np.ndarray], np.ndarray] | None = None
) -> np.ndarray:
    """Flip all faces if they face inward: by the signed volume (closed meshes), else by
    the agreement of the face normals with the reference directions ``outward(centers)``."""
    nrm = _face_normals(v, f)
    cen = v[f].mean(axis=1)
    if outward is None:
        score = np.einsum("ij,ij->", cen, nrm)  # 6 * signed volume
    else:
        score = np.einsum("ij,ij->", outward(cen), nrm)
    return f if score > 0 else f[:, ::-1].copy()
