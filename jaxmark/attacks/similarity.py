"""Similarity transforms: rotation, uniform scaling, translation.

* :func:`similarity_transform` applies a given ``x -> s R (x - c) + c + t``.
* :func:`random_similarity` is the paper's attack A (Konstantinides et al. 2009,
  Section V: "similarity transformations are combined with any of the aforementioned
  attacks"); the paper gives no ranges, the defaults here are ours.
* :func:`liris_similarity` is the similarity attack of the LIRIS benchmark (Wang,
  Lavoue, Denis, Baskurt, He, "A benchmark for 3D mesh watermarking", SMI 2010).

Rotation and scaling act about the vertex mean ``c`` (the benchmark's "object centre"),
so the translation ``t`` is exactly how far the vertex mean moves.
"""

from __future__ import annotations

import numpy as np

from ._mesh import as_arrays, surface_centroid

__all__ = [
    "axis_angle_matrix",
    "liris_similarity",
    "random_rotation_matrix",
    "random_similarity",
    "similarity_transform",
]


def random_rotation_matrix(rng: np.random.Generator) -> np.ndarray:
    """A rotation ``(3, 3)`` drawn uniformly (Haar measure) on SO(3).

    From a unit quaternion with four independent standard normal components, which is
    uniform on the 3-sphere and hence Haar-uniform on SO(3) (Shoemake 1992).
    """
    q = rng.standard_normal(4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def axis_angle_matrix(axis, angle: float) -> np.ndarray:
    """Rotation ``(3, 3)`` by ``angle`` radians about the unit vector ``axis`` (Rodrigues)."""
    k = np.asarray(axis, dtype=np.float64)
    k = k / np.linalg.norm(k)
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * kx + (1 - np.cos(angle)) * (kx @ kx)


def similarity_transform(
    vertices,
    faces,
    *,
    rotation=None,
    scale: float = 1.0,
    translation=(0.0, 0.0, 0.0),
    center=None,
    seed: int | None = None,
):
    """Apply ``x -> scale * R (x - c) + c + translation`` to every vertex.

    Parameters
    ----------
    vertices : (n, 3) float array; faces : (m, 3) int array (returned unchanged).
    rotation : (3, 3) proper rotation matrix (orthonormal, det +1); identity if None.
    scale : uniform scale factor, > 0.
    translation : (3,) translation.
    center : (3,) centre ``c`` of rotation and scaling; the vertex mean if None.
    seed : ignored (deterministic attack).

    Returns ``(vertices (n, 3), faces (m, 3))``.
    """
    v, f = as_arrays(vertices, faces)
    r = np.eye(3) if rotation is None else np.asarray(rotation, dtype=np.float64)
    if r.shape != (3, 3) or not np.allclose(r @ r.T, np.eye(3), atol=1e-9):
        raise ValueError("rotation must be an orthonormal (3, 3) matrix")
    if np.linalg.det(r) < 0:
        raise ValueError("rotation must be proper (det +1), not a reflection")
    if not scale > 0:
        raise ValueError(f"scale must be positive, got {scale}")
    c = v.mean(axis=0) if center is None else np.asarray(center, dtype=np.float64)
    t = np.asarray(translation, dtype=np.float64).reshape(3)
    return scale * (v - c) @ r.T + c + t, f.copy()


def random_similarity(
    vertices,
    faces,
    *,
    scale_range: tuple[float, float] = (0.5, 2.0),
    translation_range: float = 1.0,
    seed: int,
):
    """Paper attack A: a random similarity transform.

    Rotation uniform (Haar) on SO(3); scale uniform in ``[scale_range[0],
    scale_range[1])``; translation uniform in ``[-T, T]`` per axis with ``T =
    translation_range`` times the largest distance of a vertex from the surface centre
    of mass. The paper (Section V) names the attack but not its ranges: these defaults
    are ours. Rotation and scale act about the vertex mean.

    Parameters
    ----------
    vertices : (n, 3) float array; faces : (m, 3) int array (returned unchanged).
    scale_range : (low, high), 0 < low <= high.
    translation_range : translation bound in units of the mesh radius.
    seed : seed of ``numpy.random.default_rng``.

    Returns ``(vertices (n, 3), faces (m, 3))``.
    """
    v, f = as_arrays(vertices, faces)
    lo, hi = scale_range
    if not 0 < lo <= hi:
        raise ValueError(f"scale_range must satisfy 0 < low <= high, got {scale_range}")
    rng = np.random.default_rng(seed)
    r = random_rotation_matrix(rng)
    s = rng.uniform(lo, hi)
    radius = np.linalg.norm(v - surface_centroid(v, f), axis=1).max() if len(v) else 0.0
    t = rng.uniform(-1.0, 1.0, 3) * translation_range * radius
    return similarity_transform(v, f, rotation=r, scale=s, translation=t)


def liris_similarity(
    vertices,
    faces,
    *,
    translation: bool = True,
    rotation: bool = True,
    scaling: bool = True,
    max_translation: float = 5.0,
    scale_range: tuple[float, float] = (0.1, 10.0),
    seed: int,
):
    """LIRIS benchmark similarity: translation, rotation, uniform scaling, or a mix.

    With ``L`` the mean distance of the vertices to their mean (the benchmark's
    normalisation length): translation uniform in ``[-max_translation L,
    max_translation L]`` on each axis; rotation about an axis uniform on the sphere by
    an angle uniform in ``[0, 2 pi)``; scale uniform in ``[0.1, 10)``. All three are
    drawn every time (so switching one off does not change the others' values) and the
    flags choose which are applied; the benchmark's "similarity" attack applies all
    three. Rotation and scale act about the vertex mean.

    Parameters
    ----------
    vertices : (n, 3) float array; faces : (m, 3) int array (returned unchanged).
    translation, rotation, scaling : which components to apply.
    max_translation : translation bound in mean distances (benchmark: 5).
    scale_range : scale bounds (benchmark: [0.1, 10)).
    seed : seed of ``numpy.random.default_rng``.

    Returns ``(vertices (n, 3), faces (m, 3))``.
    """
    v, f = as_arrays(vertices, faces)
    rng = np.random.default_rng(seed)
    c = v.mean(axis=0)
    mean_dist = np.linalg.norm(v - c, axis=1).mean() if len(v) else 0.0
    t = rng.uniform(-max_translation, max_translation, 3) * mean_dist
    axis = rng.standard_normal(3)
    angle = rng.uniform(0.0, 2.0 * np.pi)
    s = rng.uniform(*scale_range)
    return similarity_transform(
        v,
        f,
        rotation=axis_angle_matrix(axis, angle) if rotation else None,
        scale=s if scaling else 1.0,
        translation=t if translation else np.zeros(3),
        center=c,
    )
