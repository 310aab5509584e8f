"""Geometric distortion between two meshes: MRMS (Metro), Hausdorff, vertex RMS.

Surface-to-surface measures follow Metro (Cignoni, Rocchini, Scopigno, "Metro:
measuring error on simplified surfaces", Computer Graphics Forum 1998): sample points
on one surface, take each sample's distance to the other surface (here
``igl.point_mesh_squared_distance``, exact point-to-triangle distance with an AABB
tree), and summarise; do it both ways.

* MRMS, the "maximum root mean square" error of Table II of the paper (after Cho et
  al., IEEE TSP 2007): ``max(RMS(A -> B), RMS(B -> A)) / diag(A)``, with ``diag(A)`` the
  diagonal of the axis-aligned bounding box of the first mesh's referenced vertices
  (unreferenced vertices, such as the bunny file's 1,113, are not part of the surface).
* Hausdorff: ``max(max(A -> B), max(B -> A))`` over the same samples, absolute and
  divided by ``diag(A)``. Sampled, it is a lower bound of the true Hausdorff distance.
* Vertex RMS: ``sqrt(mean |v_i - w_i|^2)`` for two meshes with the same vertices in
  the same order.

Meshes are plain arrays: ``vertices`` ``(n, 3)`` float, ``faces`` ``(m, 3)`` int.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "SurfaceDistance",
    "bounding_box_diagonal",
    "hausdorff_distance",
    "mrms",
    "point_to_surface_distance",
    "sample_surface",
    "surface_distance",
    "vertex_rms",
]

_SAMPLINGS = ("stratified", "random")


def _arrays(vertices, faces):
    v = np.ascontiguousarray(np.asarray(vertices, dtype=np.float64))
    f = np.ascontiguousarray(np.asarray(faces, dtype=np.int64))
    if v.ndim != 2 or v.shape[1] != 3 or f.ndim != 2 or f.shape[1] != 3:
        raise ValueError(f"need vertices (n, 3) and faces (m, 3), got {v.shape}, {f.shape}")
    if len(f) == 0:
        raise ValueError("the mesh has no faces")
    if f.min() < 0 or f.max() >= len(v):
        raise ValueError("face indices out of range")
    return v, f


def bounding_box_diagonal(vertices) -> float:
    """Length of the diagonal of the axis-aligned bounding box of ``vertices (n, 3)``."""
    v = np.asarray(vertices, dtype=np.float64)
    return float(np.linalg.norm(v.max(axis=0) - v.min(axis=0)))


def sample_surface(
    vertices, faces, n_samples: int, *, seed: int = 0, sampling: str = "stratified"
) -> tuple[np.ndarray, np.ndarray]:
    """Draw ``n_samples`` points area-uniformly on a triangle mesh.

    ``sampling="random"``: faces drawn independently with probability proportional to
    area (multinomial). ``sampling="stratified"`` (default): face ``f`` gets
    ``floor(n A_f / A)`` or one more sample, by systematic rounding of the cumulative
    expected counts with one uniform offset, so every face gets its expected share up
    to one sample (Metro's own default is a per-face "similar triangles" stratification;
    this is the same idea). Within a face the points are uniform (``sqrt`` warping of
    two uniforms). Both are unbiased for area integrals.

    Parameters
    ----------
    vertices : (n, 3) float array; faces : (m, 3) int array.
    n_samples : number of points, >= 1.
    seed : seed of ``numpy.random.default_rng``.
    sampling : "stratified" or "random".

    Returns ``(points (n_samples, 3), face_index (n_samples,))``.
    """
    v, f = _arrays(vertices, faces)
    if sampling not in _SAMPLINGS:
        raise ValueError(f"sampling must be one of {_SAMPLINGS}, got {sampling!r}")
    rng = np.random.default_rng(seed)
    t = v[f]
    area = 0.5 * np.linalg.norm(np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]), axis=1)
    total = area.sum()
    if not total > 0:
        raise ValueError("the mesh has zero area")
    if sampling == "random":
        face = rng.choice(len(f), size=n_samples, p=area / total)
    else:
        cum = np.concatenate([[0.0], np.cumsum(area)]) * (n_samples / total)
        edges = np.floor(cum + rng.uniform())
        counts = np.diff(edges).astype(np.int64)
        counts[-1] += n_samples - counts.sum()  # guard against round-off at the end
        face = np.repeat(np.arange(len(f)), counts)
    r1 = np.sqrt(rng.uniform(size=n_samples))
    r2 = rng.uniform(size=n_samples)
    tf = t[face]
    points = (
        (1.0 - r1)[:, None] * tf[:, 0]
        + (r1 * (1.0 - r2))[:, None] * tf[:, 1]
        + (r1 * r2)[:, None] * tf[:, 2]
    )
    return points, face


def point_to_surface_distance(points, vertices, faces) -> np.ndarray:
    """Unsigned distance ``(k,)`` from each of ``points (k, 3)`` to the triangles of a mesh.

    ``igl.point_mesh_squared_distance(P, V, F) -> (sqrD, I, C)``; unreferenced vertices
    play no part.
    """
    import igl

    v, f = _arrays(vertices, faces)
    p = np.ascontiguousarray(np.asarray(points, dtype=np.float64))
    sq, _, _ = igl.point_mesh_squared_distance(p, v, f)
    return np.sqrt(np.maximum(np.asarray(sq), 0.0))


@dataclass(frozen=True)
class SurfaceDistance:
    """Sampled distances between surfaces A and B (``ab``: samples on A to surface B).

    ``diagonal`` is the bounding-box diagonal of A's referenced vertices; ``n_samples``
    the samples per surface.
    """

    rms_ab: float
    rms_ba: float
    mean_ab: float
    mean_ba: float
    max_ab: float
    max_ba: float
    diagonal: float
    n_samples: int

    @property
    def rms(self) -> float:
        """Larger of the two one-sided RMS distances (absolute)."""
        return max(self.rms_ab, self.rms_ba)

    @property
    def mrms(self) -> float:
        """Metro MRMS: ``max(rms_ab, rms_ba) / diagonal``."""
        return self.rms / self.diagonal

    @property
    def hausdorff(self) -> float:
        """Symmetric (sampled) Hausdorff distance, absolute."""
        return max(self.max_ab, self.max_ba)

    @property
    def relative_hausdorff(self) -> float:
        """Hausdorff distance divided by ``diagonal``."""
        return self.hausdorff / self.diagonal


def surface_distance(
    vertices_a,
    faces_a,
    vertices_b,
    faces_b,
    *,
    n_samples: int = 100_000,
    seed: int = 0,
    sampling: str = "stratified",
) -> SurfaceDistance:
    """Metro-style two-way sampled distances between meshes A and B.

    Parameters
    ----------
    vertices_a, faces_a : mesh A, (n, 3) float and (m, 3) int (its bounding box
        normalises the relative figures).
    vertices_b, faces_b : mesh B, (n', 3) float and (m', 3) int.
    n_samples : samples on each surface (default 100,000).
    seed : seed; A and B get independent streams derived from it.
    sampling : "stratified" or "random" (see :func:`sample_surface`).

    Returns a :class:`SurfaceDistance`.
    """
    va, fa = _arrays(vertices_a, faces_a)
    vb, fb = _arrays(vertices_b, faces_b)
    seed_a, seed_b = np.random.SeedSequence(seed).spawn(2)
    pa, _ = sample_surface(va, fa, n_samples, seed=seed_a.generate_state(1)[0], sampling=sampling)
    pb, _ = sample_surface(vb, fb, n_samples, seed=seed_b.generate_state(1)[0], sampling=sampling)
    dab = point_to_surface_distance(pa, vb, fb)
    dba = point_to_surface_distance(pb, va, fa)
    return SurfaceDistance(
        rms_ab=float(np.sqrt(np.mean(dab**2))),
        rms_ba=float(np.sqrt(np.mean(dba**2))),
        mean_ab=float(dab.mean()),
        mean_ba=float(dba.mean()),
        max_ab=float(dab.max()),
        max_ba=float(dba.max()),
        diagonal=bounding_box_diagonal(va[np.unique(fa)]),
        n_samples=int(n_samples),
    )


def mrms(
    vertices_a,
    faces_a,
    vertices_b,
    faces_b,
    *,
    n_samples: int = 100_000,
    seed: int = 0,
    sampling: str = "stratified",
) -> float:
    """MRMS as Metro reports it: the larger one-sided RMS distance over A's bbox diagonal.

    Arguments as in :func:`surface_distance`. Returns a float (dimensionless).
    """
    return surface_distance(
        vertices_a, faces_a, vertices_b, faces_b, n_samples=n_samples, seed=seed, sampling=sampling
    ).mrms


def hausdorff_distance(
    vertices_a,
    faces_a,
    vertices_b,
    faces_b,
    *,
    n_samples: int = 100_000,
    seed: int = 0,
    sampling: str = "stratified",
) -> tuple[float, float]:
    """Sampled symmetric Hausdorff distance: ``(absolute, relative to A's bbox diagonal)``.

    Arguments as in :func:`surface_distance`.
    """
    d = surface_distance(
        vertices_a, faces_a, vertices_b, faces_b, n_samples=n_samples, seed=seed, sampling=sampling
    )
    return d.hausdorff, d.relative_hausdorff


def vertex_rms(vertices_a, vertices_b, *, relative: bool = False) -> float:
    """RMS of the vertex displacements ``sqrt(mean_i |a_i - b_i|^2)``.

    Parameters
    ----------
    vertices_a, vertices_b : (n, 3) float arrays with the same vertices in the same order.
    relative : divide by the bounding-box diagonal of ``vertices_a``.
    """
    a = np.asarray(vertices_a, dtype=np.float64)
    b = np.asarray(vertices_b, dtype=np.float64)
    if a.shape != b.shape or a.ndim != 2 or a.shape[1] != 3:
        raise ValueError(f"need two (n, 3) arrays of the same shape, got {a.shape}, {b.shape}")
    value = float(np.sqrt(np.mean(np.sum((a - b) ** 2, axis=1))))
    return value / bounding_box_diagonal(a) if relative else value
