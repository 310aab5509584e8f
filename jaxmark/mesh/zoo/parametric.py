"""Zoo shapes that are one parametric map each: a torus, an open tube, an open half
ellipsoid and a relief plate, tessellated in rings (:mod:`.rings`).

They give the topologies the tests need (genus 1; open with two boundary loops; open
with one, curved or nearly flat) with relief for a watermark to live in.
"""

from __future__ import annotations

import numpy as np

from jaxmark.mesh.zoo.common import TAU, MeshArrays, check_args, orient, warp_space
from jaxmark.mesh.zoo.rings import ring_mesh

__all__ = ["open_hemisphere", "open_tube", "relief_plate", "torus"]


def torus(n: int = 10_000, jitter: float = 0.0, seed: int = 0, relief: float = 1.0) -> MeshArrays:
    """A bumpy, asymmetric torus (genus 1, closed, one component), about ``n`` vertices.

    The tube radius, the radius of the core circle and the height vary around the torus,
    and the cross-section is bean-shaped. Rings run around the main axis.
    """
    check_args(n, jitter)

    def fun(v, u):
        big = 1.0 + 0.10 * np.sin(u + 0.3) + 0.04 * np.cos(2 * u - 1.0)
        r = 0.34 * (1.0 + 0.22 * np.cos(u - 0.7))
        bump = (
            0.10 * np.sin(5 * u + 2 * v + 0.4)
            + 0.07 * np.cos(3 * u - 3 * v + 1.3)
            + 0.05 * np.sin(9 * u - v + 2.1)
        )
        r = r * (1.0 + relief * bump)
        rho = big + r * np.cos(v)
        z = r * (0.9 * np.sin(v) + 0.2 * np.cos(v) ** 2) + 0.08 * np.sin(u) ** 3
        p = np.stack(np.broadcast_arrays(rho * np.cos(u), 0.9 * rho * np.sin(u), z), axis=-1)
        return warp_space(p, (0.03, 0.0, 0.02, 0.05, 0.0, 0.0, 0.04, -0.03, 0.02))

    v, f = ring_mesh(fun, 0.0, TAU, "periodic", n, jitter, seed)
    return v, orient(v, f)


def open_tube(
    n: int = 8_000, jitter: float = 0.0, seed: int = 0, relief: float = 1.0
) -> MeshArrays:
    """An open, bumpy tube (genus 0, two boundary loops), about ``n`` vertices.

    A cylinder-like surface around a gently curved axis, widening towards one end, with an
    elliptic cross-section; normals point away from the axis.
    """
    check_args(n, jitter)
    v, f = ring_mesh(_tube_fun(relief), 0.0, 1.0, "open", n, jitter, seed)
    return v, orient(v, f, _tube_outward)


def _tube_axis(t):
    return 0.25 * t**2 - 0.1 * t, 0.12 * t**3, 2.6 * t


def _tube_fun(relief: float):
    def fun(t, phi):
        cx, cy, cz = _tube_axis(t)
        r = 0.55 * (1.0 + 0.35 * t - 0.25 * t**2 + 0.08 * np.sin(3 * t))
        bump = (
            0.06 * np.sin(4 * phi + 7 * t)
            + 0.05 * np.cos(3 * phi - 11 * t + 0.5)
            + 0.035 * np.sin(phi + 17 * t - 1.0)
        )
        r = r * (1.0 + relief * bump)
        x = cx + 1.1 * r * np.cos(phi)
        y = cy + 0.9 * r * (np.sin(phi) + 0.15 * np.cos(phi) ** 2)
        return np.stack(np.broadcast_arrays(x, y, cz), axis=-1)

    return fun


def _tube_outward(c):
    cx, cy, _ = _tube_axis(c[:, 2] / 2.6)
    return np.stack([c[:, 0] - cx, c[:, 1] - cy, np.zeros(len(c))], axis=1)


def open_hemisphere(
    n: int = 6_000, jitter: float = 0.0, seed: int = 0, relief: float = 1.0
) -> MeshArrays:
    """An open, bumpy half ellipsoid (genus 0, one boundary loop), about ``n`` vertices.

    Semi-axes 1, 0.82, 0.7, cut at its equator and bent a little; normals point outward.
    """
    check_args(n, jitter)

    def fun(t, phi):
        st = np.sin(t)
        u = np.stack(np.broadcast_arrays(st * np.cos(phi), st * np.sin(phi), np.cos(t)), -1)
        bump = (
            0.05 * np.sin(5 * u[..., 0] + 1.0) * np.cos(4 * u[..., 1] - 0.3)
            + 0.04 * np.sin(6 * u[..., 2] + 3 * u[..., 0] + 0.5)
            + 0.03 * np.cos(7 * u[..., 1] - 5 * u[..., 2] + 1.7)
        )
        r = 1.0 + 0.12 * u[..., 0] ** 3 - 0.08 * u[..., 1] ** 3 + relief * bump
        p = u * r[..., None] * np.array([1.0, 0.82, 0.7])
        return warp_space(p, (0.05, 0.0, 0.0, 0.06, 0.03, 0.0, 0.0, 0.0, 0.05))

    v, f = ring_mesh(fun, 0.0, 0.5 * np.pi, "pole_open", n, jitter, seed)
    return v, orient(v, f, lambda c: c)


def relief_plate(
    n: int = 8_000, jitter: float = 0.0, seed: int = 0, relief: float = 1.0
) -> MeshArrays:
    """A thin plate with relief: the height field ``z = h(x, y)`` over an irregular,
    elongated (non-square, non-symmetric) planar domain; open, one boundary loop, normals
    towards +z. About ``n`` vertices.
    """
    check_args(n, jitter)

    def fun(rho, th):
        rb = 1.0 + 0.12 * np.cos(th - 0.4) + 0.07 * np.sin(2 * th + 0.9) + 0.04 * np.cos(3 * th + 2)
        x = 1.35 * rho * rb * np.cos(th)
        y = rho * rb * np.sin(th)
        z = 0.06 * x**2 - 0.04 * y**2 + 0.03 * x * y + 0.02 * x**3
        z = z + relief * (
            0.035 * np.sin(4 * x + 0.5) * np.cos(3 * y - 0.2)
            + 0.025 * np.sin(7 * x - 5 * y + 1.0)
            + 0.02 * np.cos(9 * y + 2 * x)
        )
        return np.stack(np.broadcast_arrays(x, y, z), axis=-1)

    v, f = ring_mesh(fun, 0.0, 1.0, "pole_open", n, jitter, seed)
    return v, orient(v, f, lambda c: np.broadcast_to([0.0, 0.0, 1.0], c.shape))
