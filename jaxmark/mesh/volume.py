"""A normalization frame (Section IV.A) from the moments of the enclosed VOLUME.

The paper normalizes by the moments of the smoothed copy. Surface or vertex
statistics move when the tessellation changes (vertex means) or when noise and
smoothing change the surface's area; the volume a surface encloses barely moves
under any of them (the idea of Wang, Lavoué, Denis and Baskurt, "Robust and
blind mesh watermarking based on volume moments", 2011). So:

* the raw surface is closed for the integral only: each boundary loop by a cone
  to the loop's length-weighted centroid (a point of the curve, not of its
  vertex count); each connected component counts with its own orientation
  (a component whose signed volume is negative is taken reversed);
* translation: the centroid of the volume; rotation: its inertia axes, by
  decreasing variance, signs from the volume's third moments along the first two
  axes (int t^3 dV = int t^4 / 4 (n . e) dA, divergence theorem), the third axis
  their cross product, so that the frame is a proper rotation;
* scale: sqrt(3/5) / sqrt(trace of the covariance), so that a unit ball maps to
  a unit ball.

Every quantity is an integral over the triangles (exact polynomial quadrature),
so a new tessellation of the same surface gives the same frame to rounding.
A point x maps to ``scale * R @ (x - centroid)``.
"""

from __future__ import annotations

import numpy as np

from jaxmark.mesh.frame import Frame
from jaxmark.mesh.geometry import boundary_loops, connected_components

# Radon's 7-point degree-5 rule (barycentric points, weights summing to 1).
_A, _B = (6.0 - np.sqrt(15.0)) / 21.0, (6.0 + np.sqrt(15.0)) / 21.0
_WA, _WB = (155.0 - np.sqrt(15.0)) / 1200.0, (155.0 + np.sqrt(15.0)) / 1200.0
_RULE = np.array(
    [[1 / 3, 1 / 3, 1 / 3], [1 - 2 * _A, _A, _A], [_A, 1 - 2 * _A, _A], [_A, _A, 1 - 2 * _A],
     [1 - 2 * _B, _B, _B], [_B, 1 - 2 * _B, _B], [_B, _B, 1 - 2 * _B]]
)  # fmt: skip
_RULE_W = np.array([9 / 40, _WA, _WA, _WA, _WB, _WB, _WB])


def closed_triangles(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(T, 3, 3) corner positions of the faces, each component oriented so that its
    closed volume is positive, plus one cone per boundary loop to the loop's
    length-weighted centroid (see the module docstring)."""
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    tris = [v[f]]
    for loop in boundary_loops(f):
        a, b = v[loop], v[np.roll(loop, -1)]
        length = np.linalg.norm(b - a, axis=1)
        apex = (length[:, None] * 0.5 * (a + b)).sum(axis=0) / max(length.sum(), 1e-300)
        tris.append(np.stack([b, a, np.broadcast_to(apex, a.shape)], axis=1))
    t = np.concatenate(tris)
    # Orientation per component (caps belong to their loop's component).
    labels = connected_components(len(v), f)
    comp = [labels[f[:, 0]]]
    for loop in boundary_loops(f):
        comp.append(np.full(len(loop), labels[loop[0]]))
    comp = np.concatenate(comp)
    o = t.reshape(-1, 3).mean(axis=0)
    vol = _tet_volumes(t, o)
    sign = np.sign(np.bincount(comp, weights=vol))
    sign[sign == 0] = 1.0
    flip = sign[comp] < 0
    t[flip] = t[flip][:, ::-1]
    return t


def _tet_volumes(t: np.ndarray, o: np.ndarray) -> np.ndarray:
    a, b, c = t[:, 0] - o, t[:, 1] - o, t[:, 2] - o
    return np.einsum("ij,ij->i", a, np.cross(b, c)) / 6.0


def volume_moments(t: np.ndarray):
    """(volume, centroid (3,), covariance (3, 3)) of the solid bounded by the
    closed, outward-oriented triangles t (T, 3, 3)."""
    o = t.reshape(-1, 3).mean(axis=0)
    a, b, c = t[:, 0] - o, t[:, 1] - o, t[:, 2] - o
    vol = np.einsum("ij,ij->i", a, np.cross(b, c)) / 6.0
    total = vol.sum()
    if not total > 0:
        raise ValueError("the surface encloses no volume; cannot normalize it")
    s = a + b + c
    mu = (vol @ s) / (4.0 * total)
    m2 = (
        np.einsum("t,ti,tj->ij", vol, a, a) + np.einsum("t,ti,tj->ij", vol, b, b)
        + np.einsum("t,ti,tj->ij", vol, c, c) + np.einsum("t,ti,tj->ij", vol, s, s)
    ) / (20.0 * total)  # fmt: skip
    return total, o + mu, m2 - np.outer(mu, mu)


def volume_frame(vertices: np.ndarray, faces: np.ndarray) -> Frame:
    """The volume-moment frame of a mesh; see the module docstring."""
    t = closed_triangles(vertices, faces)
    _, centroid, cov = volume_moments(t)
    evals, evecs = np.linalg.eigh(0.5 * (cov + cov.T))
    axes = evecs[:, ::-1].T.copy()
    p = np.einsum("kj,tjd->tkd", _RULE, t) - centroid
    area_vec = 0.5 * np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
    for k in range(2):
        e = axes[k]
        third = ((p @ e) ** 4 / 4.0) @ _RULE_W @ (area_vec @ e)
        if third < 0:
            axes[k] = -axes[k]
    axes[2] = np.cross(axes[0], axes[1])
    return Frame(centroid=centroid, rotation=axes, scale=float(np.sqrt(0.6 / evals.sum())))
