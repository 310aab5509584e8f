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

import functools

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


def closed_triangles(
    vertices: np.ndarray, faces: np.ndarray, loops=None, labels=None
) -> np.ndarray:
    """(T, 3, 3) corner positions of the faces, each component oriented so that its
    closed volume is positive, plus one cone per boundary loop to the loop's
    length-weighted centroid (see the module docstring). ``loops`` (the faces'
    :func:`~jaxmark.mesh.geometry.boundary_loops`) and ``labels`` (the vertices'
    connected components) depend on the connectivity only: a caller that analyses
    many positions of one mesh passes them."""
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    tris = [v[f]]
    loops = boundary_loops(f) if loops is None else loops
    for loop in loops:
        a, b = v[loop], v[np.roll(loop, -1)]
        length = np.linalg.norm(b - a, axis=1)
        apex = (length[:, None] * 0.5 * (a + b)).sum(axis=0) / max(length.sum(), 1e-300)
        tris.append(np.stack([b, a, np.broadcast_to(apex, a.shape)], axis=1))
    t = np.concatenate(tris)
    # Orientation per component (caps belong to their loop's component).
    labels = connected_components(len(v), f) if labels is None else labels
    comp = [labels[f[:, 0]]]
    for loop in loops:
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
    return framed_volume(vertices, faces)[0]


def framed_volume(vertices: np.ndarray, faces: np.ndarray, loops=None, labels=None):
    """(the volume-moment frame, the volume's covariance (3, 3) in that frame) of a
    mesh: the second from the first integral, transformed (the moments of a solid
    move with a similarity exactly), not integrated again. ``loops``, ``labels``:
    see :func:`closed_triangles`."""
    t = closed_triangles(vertices, faces, loops, labels)
    _, centroid, cov = volume_moments(t)
    evals, evecs = np.linalg.eigh(0.5 * (cov + cov.T))
    axes = evecs[:, ::-1].T.copy()
    area_vec = 0.5 * np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
    corners = t.reshape(-1, 3)
    for k in range(2):
        e = axes[k]
        pe = (corners @ e).reshape(-1, 3) @ _RULE.T - centroid @ e  # (T, 7): rule points on e
        p2 = pe * pe
        third = ((p2 * p2 / 4.0) @ _RULE_W) @ (area_vec @ e)
        if third < 0:
            axes[k] = -axes[k]
    axes[2] = np.cross(axes[0], axes[1])
    scale = float(np.sqrt(0.6 / evals.sum()))
    cov_n = scale**2 * axes @ cov @ axes.T
    return Frame(centroid=centroid, rotation=axes, scale=scale), 0.5 * (cov_n + cov_n.T)


def closing_structure(n_vertices: int, faces: np.ndarray, loops=None):
    """What :func:`volume_moments_jax` needs to close and orient a surface: the faces
    (m, 3) with each component's orientation made outward (rows reversed where its
    signed volume is negative), and per boundary edge (its two vertices in cap
    order, its loop). Depends on the connectivity and, for the orientation, on the
    current positions (taken from ``closed_triangles``'s rule). ``loops``: the faces'
    boundary loops, when the caller has them."""
    f = np.asarray(faces, dtype=np.int64)
    loops = boundary_loops(f) if loops is None else loops
    a = np.concatenate([np.roll(lp, -1) for lp in loops]) if loops else np.zeros(0, np.int64)
    b = np.concatenate(loops) if loops else np.zeros(0, np.int64)
    lid = np.concatenate([np.full(len(lp), k) for k, lp in enumerate(loops)]) if loops else a
    return f, a, b, lid, len(loops)


def volume_moments_jax(y, structure, flip):
    """(10,) volume, first moments (3) and second moments (6: xx, yy, zz, xy, xz, yz)
    of the solid a surface closes, as a JAX function of the positions y (n, 3), for
    the embedder's constraint that a step leaves the normalization frame in place.
    ``flip`` (m + caps,) is +1 or -1 per triangle (the component orientation)."""
    import jax
    import jax.numpy as jnp

    f, a, b, lid, n_loops = structure
    tri = y[f]
    if n_loops:
        pa, pb = y[a], y[b]
        ln = jnp.linalg.norm(pb - pa, axis=1)
        mid = 0.5 * (pa + pb) * ln[:, None]
        apex = (
            jax.ops.segment_sum(mid, lid, n_loops) / jax.ops.segment_sum(ln, lid, n_loops)[:, None]
        )
        caps = jnp.stack([pa, pb, apex[lid]], axis=1)
        tri = jnp.concatenate([tri, caps])
    p, q, r = tri[:, 0], tri[:, 1], tri[:, 2]
    vol = flip * jnp.einsum("ij,ij->i", p, jnp.cross(q, r)) / 6.0
    s = p + q + r
    m1 = vol @ s / 4.0
    sq = p * p + q * q + r * r + s * s
    cr = lambda i, j: p[:, i] * p[:, j] + q[:, i] * q[:, j] + r[:, i] * r[:, j] + s[:, i] * s[:, j]  # noqa: E731
    m2 = jnp.stack([vol @ sq[:, 0], vol @ sq[:, 1], vol @ sq[:, 2], vol @ cr(0, 1), vol @ cr(0, 2),
                    vol @ cr(1, 2)]) / 20.0  # fmt: skip
    return jnp.concatenate([vol.sum()[None], m1, m2])


def volume_moments_jacobian(y, structure, flip) -> np.ndarray:
    """(10, n, 3): the derivative of :func:`volume_moments_jax` with respect to the
    positions y (n, 3), compiled once per connectivity (reverse mode, 10 rows)."""
    f, a, b, lid, n_loops = structure
    return np.asarray(_moments_jacobian_fn()(y, f, a, b, lid, flip, n_loops))


@functools.cache
def _moments_jacobian_fn():
    """The jitted Jacobian of :func:`volume_moments_jax` (built on first use: this
    module does not import JAX until then)."""
    import jax

    def jac(y, f, a, b, lid, flip, n_loops):
        return jax.jacrev(volume_moments_jax)(y, (f, a, b, lid, n_loops), flip)

    return jax.jit(jac, static_argnums=6)


def triangle_flips(vertices, structure, labels=None) -> np.ndarray:
    """+1 / -1 per triangle of :func:`volume_moments_jax` (faces, then caps): the sign
    that makes each component's closed volume positive (as in ``closed_triangles``).
    ``labels``: the vertices' connected components, when the caller has them."""
    f, a, b, lid, n_loops = structure
    v = np.asarray(vertices, dtype=np.float64)
    labels = connected_components(len(v), f) if labels is None else labels
    comp = np.concatenate([labels[f[:, 0]], labels[b]]) if n_loops else labels[f[:, 0]]
    tri = closed_triangles_unoriented(v, structure)
    o = tri.reshape(-1, 3).mean(axis=0)
    vol = _tet_volumes(tri, o)
    sign = np.sign(np.bincount(comp, weights=vol))
    sign[sign == 0] = 1.0
    return sign[comp]


def closed_triangles_unoriented(v, structure) -> np.ndarray:
    f, a, b, lid, n_loops = structure
    tri = [v[f]]
    if n_loops:
        pa, pb = v[a], v[b]
        ln = np.linalg.norm(pb - pa, axis=1)
        apex = np.zeros((n_loops, 3))
        np.add.at(apex, lid, 0.5 * (pa + pb) * ln[:, None])
        apex /= np.bincount(lid, weights=ln, minlength=n_loops)[:, None]
        tri.append(np.stack([pa, pb, apex[lid]], axis=1))
    return np.concatenate(tri)
