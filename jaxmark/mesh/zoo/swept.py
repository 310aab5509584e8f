"""Zoo shapes swept along a planar spine: a bent capsule and a C-shaped body.

They are elongated and not star-shaped (the C's centroid lies outside it), where rays
from the centroid miss; closed genus-0 bodies tessellated in rings (:mod:`.rings`).
"""

from __future__ import annotations

import numpy as np

from jaxmark.mesh.zoo.common import MeshArrays, check_args, orient, warp_space
from jaxmark.mesh.zoo.rings import ring_mesh

__all__ = ["bent_capsule", "c_shape"]


def _swept(profile, spine, frame, bump, relief: float, ell: tuple[float, float, float]):
    """A closed genus-0 body swept along a planar spine: ``profile(theta) -> (s, r)`` with
    ``r = 0`` at ``theta = 0, pi`` (the poles), ``spine(s)`` the centre line and
    ``frame(s) -> (n, b)`` unit vectors across it; ``bump(s, phi)`` the relative relief;
    the cross-section is ``(ell[0] cos phi, ell[1] (sin phi + ell[2] cos^2 phi))`` (bean-like)."""

    def fun(theta, phi):
        s, r = profile(theta)
        r = r * (1.0 + relief * bump(s, phi) * np.sin(theta) ** 2)
        nv, bv = frame(s)
        c = spine(s)
        off = ell[0] * r * np.cos(phi)
        off2 = ell[1] * r * (np.sin(phi) + ell[2] * np.cos(phi) ** 2)
        return c + off[..., None] * nv + off2[..., None] * bv

    return fun


def _capsule_profile(half: float, radius: float, fat: float):
    """A smooth capsule-like meridian: nearly round caps of about ``radius`` and a nearly
    straight middle; ``fat`` makes the end at ``s > 0`` thicker."""
    k = 2.5

    def profile(theta):
        ct = np.cos(theta)
        s = (half - radius) * np.tanh(k * ct) / np.tanh(k) + radius * ct
        r = radius * np.sin(theta) * (1.0 + fat * ct)
        return s, r

    return profile


def bent_capsule(
    n: int = 10_000, jitter: float = 0.0, seed: int = 0, relief: float = 1.0
) -> MeshArrays:
    """An elongated capsule bent like a banana (closed, genus 0; length / thickness > 4),
    thicker at one end, with an unevenly curved centre line; about ``n`` vertices."""
    check_args(n, jitter)

    def spine(s):
        return np.stack(np.broadcast_arrays(s, 0.12 * s**2 - 0.012 * s**3, 0.0 * s), axis=-1)

    def frame(s):
        dy = 0.24 * s - 0.036 * s**2
        nrm = np.sqrt(1.0 + dy**2)
        nv = np.stack(np.broadcast_arrays(-dy / nrm, 1.0 / nrm, 0.0 * s), axis=-1)
        bv = np.stack(np.broadcast_arrays(0.0 * s, 0.0 * s, 1.0 + 0.0 * s), axis=-1)
        return nv, bv

    def bump(s, phi):
        return (
            0.10 * np.sin(2.2 * s + 3 * phi + 0.3)
            + 0.08 * np.cos(3.1 * s - 2 * phi + 1.0)
            + 0.06 * np.sin(5.3 * s + phi - 2.0)
        )

    base = _swept(_capsule_profile(3.0, 0.55, 0.18), spine, frame, bump, relief, (1.0, 0.9, 0.2))

    def fun(theta, phi):
        return warp_space(base(theta, phi), (0.0, 0.02, 0.0, 0.0, 0.04, 0.0, 0.015, 0.0, 0.01))

    v, f = ring_mesh(fun, 0.0, np.pi, "poles", n, jitter, seed)
    return v, orient(v, f)


def c_shape(n: int = 12_000, jitter: float = 0.0, seed: int = 0, relief: float = 1.0) -> MeshArrays:
    """A C-shaped closed body (genus 0, not star-shaped: its centroid lies outside it), a
    thick tube with round ends bent round about 290 degrees along a spiral arc; about ``n``
    vertices."""
    check_args(n, jitter)
    rs0 = 1.25
    half = 0.5 * np.deg2rad(290.0) * rs0

    def angle(s):
        return np.pi + s / rs0

    def spine(s):
        a = angle(s)
        rs = rs0 * (1.0 + 0.06 * s)
        return np.stack(np.broadcast_arrays(rs * np.cos(a), rs * np.sin(a), 0.0 * s), axis=-1)

    def frame(s):
        a = angle(s)
        rs = rs0 * (1.0 + 0.06 * s)
        # tangent of (rs cos a, rs sin a): d/ds, with da/ds = 1 / rs0, drs/ds = 0.06 rs0
        tx = 0.06 * rs0 * np.cos(a) - rs / rs0 * np.sin(a)
        ty = 0.06 * rs0 * np.sin(a) + rs / rs0 * np.cos(a)
        tn = np.sqrt(tx**2 + ty**2)
        nv = np.stack(np.broadcast_arrays(ty / tn, -tx / tn, 0.0 * s), axis=-1)
        bv = np.stack(np.broadcast_arrays(0.0 * s, 0.0 * s, 1.0 + 0.0 * s), axis=-1)
        return nv, bv

    def bump(s, phi):
        return (
            0.10 * np.sin(2.9 * s + 2 * phi + 0.7)
            + 0.08 * np.cos(4.3 * s - 3 * phi + 0.2)
            + 0.06 * np.sin(6.1 * s + phi + 1.1)
        )

    base = _swept(
        _capsule_profile(half, 0.42, -0.15), spine, frame, bump, relief, (1.0, 0.8, -0.15)
    )

    def fun(theta, phi):
        return warp_space(base(theta, phi), (0.0, 0.03, 0.0, 0.0, 0.02, 0.0, 0.03, -0.02, 0.02))

    v, f = ring_mesh(fun, 0.0, np.pi, "poles", n, jitter, seed)
    return v, orient(v, f)
