"""The zoo's genus-2 surface: two unequal, tilted tori joined by an analytic smooth union.

It is the one implicit shape (a ring tessellation cannot hold genus 2); it is meshed by
:mod:`.surface_nets`, with the lattice spacing calibrated once per relief so that ``n``
sets the vertex count.
"""

from __future__ import annotations

import functools

import numpy as np
from scipy.spatial.transform import Rotation

from jaxmark.mesh.zoo.common import MeshArrays, check_args, orient, warp_space
from jaxmark.mesh.zoo.surface_nets import AmbiguousCell, smin, surface_net, torus_sdf

__all__ = ["double_torus", "genus2_function"]


def genus2_function(relief: float):
    """The implicit function of the genus-2 surface at ``relief`` (negative inside)."""

    def fun(p):
        q = warp_space(p, (0.0, 0.0, 0.0, 0.06, 0.0, 0.0, 0.05, -0.04, 0.0))
        a = torus_sdf(q, (-1.0, 0.0, 0.0), (0.0, 0.05, 1.0), 1.0, 0.36)
        b = torus_sdf(q, (0.82, 0.02, 0.0), (0.0, -0.17, 1.0), 0.8, 0.29)
        x, y, z = q[:, 0], q[:, 1], q[:, 2]
        bump = (
            0.045 * np.sin(4.1 * x + 0.7) * np.sin(3.7 * y - 1.1)
            + 0.030 * np.sin(3.0 * x - 5.0 * y + 6.0 * z + 0.2)
            + 0.022 * np.cos(7.0 * x + 2.0 * y - 0.5)
        )
        return smin(a, b, 0.1) - relief * bump

    return fun


# the corners of a box that holds the genus-2 surface (for relief up to about 2)
_GENUS2_BOX = np.array([[x, y, z] for x in (-2.6, 2.0) for y in (-1.6, 1.5) for z in (-0.8, 0.7)])


def double_torus(
    n: int = 15_000, jitter: float = 0.0, seed: int = 0, relief: float = 1.0
) -> MeshArrays:
    """A genus-2 closed surface, about ``n`` vertices: two unequal, tilted tori joined by an
    analytic smooth union, with bumps.

    It is the zero set of an implicit function, meshed by surface nets on a lattice and
    projected onto the surface by Newton steps along the gradient, so the vertices lie on
    the analytic surface. ``jitter > 0`` rotates and shifts the lattice at random.
    ``n`` must be at least 1,000 (coarser lattices cannot resolve the tubes).
    """
    check_args(n, jitter, minimum=1_000)
    fun = genus2_function(relief)
    coarse = _genus2_coarse(relief)
    h = _GENUS2_H0 * np.sqrt(len(coarse) / n)
    if jitter > 0:
        rng = np.random.default_rng(seed)
        rot = Rotation.random(random_state=rng).as_matrix()
        shift = jitter * h * rng.uniform(-1.0, 1.0, 3)
    else:
        rot, shift = np.eye(3), np.zeros(3)
    # a lattice that meets the surface ambiguously (rare: near a saddle tangent to a lattice
    # plane) is shifted a little and tried again; the shift only changes the sampling
    for attempt in range(20):
        try:
            v, f = surface_net(fun, coarse, h, rot, shift + attempt * h * _SHIFTS)
        except AmbiguousCell:
            continue
        return v, orient(v, f)
    raise RuntimeError(f"double_torus: no manifold surface net at n={n}")


_GENUS2_H0 = 0.1
_SHIFTS = np.array([0.381966, 0.236068, 0.145898])


@functools.lru_cache(maxsize=8)
def _genus2_coarse(relief: float) -> np.ndarray:
    """The vertices of a coarse surface net (spacing ``_GENUS2_H0``): their number sets the
    spacing for a given ``n`` (the vertex count scales as 1/h^2), their extent the lattice."""
    for attempt in range(20):
        try:
            v, _ = surface_net(
                genus2_function(relief),
                _GENUS2_BOX,
                _GENUS2_H0,
                np.eye(3),
                attempt * _GENUS2_H0 * _SHIFTS,
                smooth=0,
            )
        except AmbiguousCell:
            continue
        v.flags.writeable = False
        return v
    raise RuntimeError("double_torus: no manifold calibration surface net")
