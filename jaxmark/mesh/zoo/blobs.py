"""Star-shaped zoo blobs: a geodesic sphere mapped onto a bumpy, anisotropic surface.

A coarse blob (about 1k vertices), a fine one (about 200k) and three separate bodies
(three components) come from the same construction; jitter rotates the sphere and
moves its vertices tangentially, so the surface stays the same.
"""

from __future__ import annotations

import numpy as np
import trimesh
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from jaxmark.mesh.zoo.common import MeshArrays, check_args, orient, warp_space

__all__ = ["coarse_blob", "fine_blob", "three_bodies"]


def _geodesic_sphere(n: int, jitter: float, seed: int) -> MeshArrays:
    """A geodesic (frequency-subdivided icosahedron) unit sphere with about ``n`` vertices.

    Frequency ``k`` gives ``10 k^2 + 2`` vertices. With ``jitter > 0`` it is randomly rotated
    and its vertices are moved tangentially by up to ``jitter / 2`` of the edge length.
    """
    k = max(2, int(round(np.sqrt(max(n - 2, 1) / 10.0))))
    ico = trimesh.creation.icosahedron()
    cv = np.asarray(ico.vertices, dtype=np.float64)
    cv /= np.linalg.norm(cv, axis=1, keepdims=True)
    cf = np.asarray(ico.faces, dtype=np.int64)
    ii, jj = np.meshgrid(np.arange(k + 1), np.arange(k + 1), indexing="ij")
    keep = ii + jj <= k
    ii, jj = ii[keep], jj[keep]
    local = -np.ones((k + 2, k + 2), np.int64)
    local[ii, jj] = np.arange(len(ii))
    up = (ii + jj) <= k - 1
    dn = (ii + jj) <= k - 2
    tri = np.concatenate(
        [
            np.stack([local[ii, jj], local[ii + 1, jj], local[ii, jj + 1]], 1)[up],
            np.stack([local[ii + 1, jj], local[ii + 1, jj + 1], local[ii, jj + 1]], 1)[dn],
        ]
    )
    a, b, c = cv[cf[:, 0]], cv[cf[:, 1]], cv[cf[:, 2]]
    wi, wj = (ii / k)[None, :, None], (jj / k)[None, :, None]
    pts = a[:, None] + (b - a)[:, None] * wi + (c - a)[:, None] * wj
    pts = pts.reshape(-1, 3)
    pts /= np.linalg.norm(pts, axis=1, keepdims=True)
    faces = (tri[None] + (np.arange(len(cf)) * len(ii))[:, None, None]).reshape(-1, 3)
    pairs = cKDTree(pts).query_pairs(1e-9, output_type="ndarray")
    graph = coo_matrix(
        (np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(pts), len(pts))
    )
    n_v, label = connected_components(graph, directed=False)
    v = np.zeros((n_v, 3))
    v[label] = pts
    f = label[faces]
    if jitter > 0:
        rng = np.random.default_rng(seed)
        v = v @ Rotation.random(random_state=rng).as_matrix().T
        edge = 1.1 / k  # about the edge length on the unit sphere
        d = rng.uniform(-1.0, 1.0, v.shape)
        d -= np.einsum("ij,ij->i", d, v)[:, None] * v
        v = v + 0.5 * jitter * edge * d / np.maximum(np.linalg.norm(d, axis=1), 1e-12)[:, None]
        v /= np.linalg.norm(v, axis=1, keepdims=True)
    return v, orient(v, f.astype(np.int64))


def _blob(
    u: np.ndarray,
    waves: np.ndarray,
    cubic: tuple[float, float, float],
    scale: tuple[float, float, float],
    warp: tuple[float, ...],
    relief: float,
) -> np.ndarray:
    """A star-shaped bumpy surface: the unit directions ``u`` mapped to their points.

    ``waves`` rows are (amplitude, wx, wy, wz, phase): plane waves restricted to the sphere.
    """
    r = 1.0 + cubic[0] * u[:, 0] ** 3 + cubic[1] * u[:, 1] ** 3 + cubic[2] * u[:, 2] ** 3
    r = r + relief * np.sum(waves[:, 0] * np.sin(u @ waves[:, 1:4].T + waves[:, 4]), axis=1)
    return warp_space(u * r[:, None] * np.asarray(scale), warp)


def _blob_mesh(n, jitter, seed, **shape) -> MeshArrays:
    u, f = _geodesic_sphere(n, jitter, seed)
    v = _blob(u, **shape)
    return v, orient(v, f)


_BODIES = (
    # (size, centre, scale, cubic, waves (amplitude, wx, wy, wz, phase))
    (
        1.0,
        (0.0, 0.0, 0.0),
        (1.3, 1.0, 0.85),
        (0.15, 0.08, -0.06),
        [[0.04, 2.1, -1.3, 1.7, 0.3], [0.03, -1.0, 2.6, 0.8, 1.9], [0.025, 3.9, 1.2, -2.9, 4.0]],
    ),
    (
        0.5,
        (2.4, 0.6, 0.2),
        (1.0, 1.25, 0.8),
        (-0.1, 0.12, 0.05),
        [[0.045, 1.7, 2.2, -1.1, 0.8], [0.03, -2.8, 0.4, 2.3, 2.5]],
    ),
    (
        0.3,
        (-0.6, -2.0, 0.5),
        (0.9, 1.1, 1.35),
        (0.08, -0.05, 0.14),
        [[0.05, -1.9, 1.4, 2.0, 1.2], [0.03, 2.5, -2.1, 0.6, 0.1]],
    ),
)


def three_bodies(
    n: int = 12_000, jitter: float = 0.0, seed: int = 0, relief: float = 1.0
) -> MeshArrays:
    """Three separate bumpy closed bodies of sizes 1, 0.5 and 0.3 (three components, each
    genus 0; the first is clearly the largest); about ``n`` vertices shared out by area."""
    check_args(n, jitter)
    weight = np.array([b[0] ** 2 * np.prod(b[2]) ** (2 / 3) for b in _BODIES])
    share = n * weight / weight.sum()
    vs, fs, off = [], [], 0
    for k, (size, centre, scale, cubic, waves) in enumerate(_BODIES):
        v, f = _blob_mesh(
            max(int(share[k]), 50),
            jitter,
            seed + k,
            waves=np.asarray(waves),
            cubic=cubic,
            scale=tuple(size * np.asarray(scale)),
            warp=(0.04 / size, 0.0, 0.0, 0.0, 0.03 / size, 0.0, 0.05 / size, 0.0, 0.0),
            relief=relief,
        )
        vs.append(v + np.asarray(centre))
        fs.append(f + off)
        off += len(v)
    return np.concatenate(vs), np.concatenate(fs)


_COARSE = {
    "waves": np.array(
        [[0.045, 2.1, -1.3, 1.7, 0.3], [0.035, -1.0, 2.6, 0.8, 1.9], [0.03, 1.4, 0.9, -2.9, 4.0]]
    ),
    "cubic": (0.22, 0.14, -0.1),
    "scale": (1.5, 1.0, 0.75),
    "warp": (0.05, 0.0, 0.0, 0.0, 0.04, 0.0, 0.06, 0.0, 0.0),
}

_FINE = {
    "waves": np.array(
        [
            [0.035, 2.1, -1.3, 1.7, 0.3],
            [0.03, -1.0, 2.6, 0.8, 1.9],
            [0.015, 5.3, 4.1, -2.2, 4.0],
            [0.012, -3.7, 6.2, 4.4, 0.6],
            [0.010, 7.5, -2.9, 5.1, 2.2],
            [0.008, -6.1, -5.8, 7.3, 5.0],
        ]
    ),
    "cubic": (0.18, -0.12, 0.1),
    "scale": (1.4, 1.1, 0.8),
    "warp": (0.0, 0.04, 0.0, 0.05, 0.0, 0.0, 0.0, 0.06, 0.0),
}


def coarse_blob(
    n: int = 1_000, jitter: float = 0.0, seed: int = 0, relief: float = 1.0
) -> MeshArrays:
    """A coarse closed genus-0 blob: egg-like, anisotropic, with broad bumps; a geodesic
    sphere of ``10 k^2 + 2`` vertices (``k`` from ``n``: 1,002 for the default) mapped onto
    the analytic surface."""
    check_args(n, jitter)
    return _blob_mesh(n, jitter, seed, relief=relief, **_COARSE)


def fine_blob(
    n: int = 200_000, jitter: float = 0.0, seed: int = 0, relief: float = 1.0
) -> MeshArrays:
    """A fine closed genus-0 blob with relief at several scales; a geodesic sphere of
    ``10 k^2 + 2`` vertices (198,812 for the default) mapped onto the analytic surface."""
    check_args(n, jitter)
    return _blob_mesh(n, jitter, seed, relief=relief, **_FINE)
