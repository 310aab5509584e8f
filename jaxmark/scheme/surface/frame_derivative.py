"""The patch frame as a JAX function of the surface, and its derivative: what the
embedder's step needs to see how moving the vertices moves each patch's frame.

The layout (:mod:`jaxmark.scheme.surface.layout`) places a patch on the host; the
functions here repeat its steps 4-6 (the window's centre steps, the zero-angle
direction, the curvature fit) with the same arithmetic on the faces the placed frame
records (``PatchFrame.support``), padded to a few sizes, so that JAX can
differentiate them with respect to the corners. A test holds them to the placed
frames (to rounding) and their Jacobians to plain reverse mode.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from jaxmark.kernel_cache import kernel
from jaxmark.scheme.sampling import RULE_POINTS, RULE_WEIGHTS
from jaxmark.scheme.surface.layout import (
    CENTRE_STEPS,
    CURVATURE_REACH,
    FIT_POINTS,
    FIT_WEIGHTS,
    WINDOW,
    across_line,
    fit_sums,
    paraboloid_curvature,
)
from jaxmark.scheme.surface.window import padded_count


def _cross_area(tri):
    """(the face cross products (P, 3), the face areas (P,)) of corners tri (P, 3, 3)
    (JAX; the area's square root kept off zero so that its derivative stays finite)."""
    cross = jnp.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    return cross, 0.5 * jnp.sqrt(jnp.sum(cross * cross, axis=1) + 1e-300)


def _faces_data(tri):
    """Rule points (P, 7, 3), their area weights (P, 7) and half the face cross
    product (P, 3) of faces with corners tri (P, 3, 3) (JAX)."""
    cross, area = _cross_area(tri)
    return (
        jnp.einsum("kj,fjd->fkd", RULE_POINTS, tri),
        area[:, None] * RULE_WEIGHTS[None, :],
        0.5 * cross,
    )


def window_sums(near, win, point, direction, radius):
    """(cw (3,), nvec (3,)): the weighted mean position and vector area of the last
    of the window's ``CENTRE_STEPS`` steps (step 4 of :func:`place_frame`) as a JAX
    function of the corner positions of ``near`` (the face the key's line meets
    first) and ``win`` (the window's faces), each a (corners (P, 3, 3), mask (P,))
    pair (padding rows masked out). The same arithmetic as :func:`place_frame`."""
    s = WINDOW * radius
    r = direction
    (tri, _) = near
    n0 = jnp.cross(tri[0, 1] - tri[0, 0], tri[0, 2] - tri[0, 0])
    # The first centre lies on the plane of the one face the key line meets; the
    # fixed-point steps shrink its weight, but in the derivative that face's
    # corners would be a lever far cheaper than the window's integral (one
    # vertex's area against the window's): the step leaves it out (CENTRE_STEPS).
    c = jax.lax.stop_gradient(point + ((tri[0, 0] - point) @ n0) / (r @ n0) * r)
    (tri, mask) = win
    pts, parea, avec = _faces_data(tri)
    rule_w = jnp.asarray(RULE_WEIGHTS)
    for k in range(CENTRE_STEPS):
        g = jnp.exp(-jnp.sum((pts - c) ** 2, axis=2) / (2 * s * s)) * mask[:, None]  # (P, 7)
        w = g * parea
        cw = jnp.einsum("fk,fkd->d", w, pts) / jnp.sum(w)
        nvec = (g @ rule_w) @ avec
        if k < CENTRE_STEPS - 1:
            c = _centre_on_line(cw, nvec / jnp.linalg.norm(nvec), point, r)
    return cw, nvec


def _centre_on_line(cw, nu, point, r):
    """Where the line point + t r meets the plane through cw with normal nu."""
    return point + ((cw - point) @ nu) / (r @ nu) * r


def window_head(cw, nvec, point, direction, reference):
    """(12,) = c, e1, e2, nu of a patch from its window's last sums (:func:`window_sums`):
    steps 4-5 of :func:`place_frame`."""
    nu = nvec / jnp.linalg.norm(nvec)
    c = _centre_on_line(cw, nu, point, direction)
    t = across_line(reference, direction)
    t = t - (t @ nu) * nu
    e1 = t / jnp.linalg.norm(t)
    e2 = jnp.cross(nu, e1)
    return jnp.concatenate([c, e1, e2, nu])


def window_of_surface(near, win, point, direction, reference, radius):
    """Steps 4-5 of :func:`place_frame` as a JAX function: (12,) = c, e1, e2, nu from
    the corner positions of ``near`` and ``win`` (:func:`window_sums`), for the
    embedder's derivatives of the frame with respect to the vertices."""
    cw, nvec = window_sums(near, win, point, direction, radius)
    return window_head(cw, nvec, point, direction, reference)


def curvature_of_surface(inner, cut, head, radius):
    """Step 6 of :func:`place_frame` as a JAX function: the curvature k around the
    frame ``head`` = c, e1, e2, nu (12,) of the faces ``inner`` (corners, mask: on the
    7-point rule) and ``cut`` (those with a corner beyond the reach: on the composite
    rule ``FIT_POINTS``), as :meth:`Surface.curvature` split them at the placed frame
    (the split is piecewise constant in the corners: it has no derivative). Each set
    is taken into the patch frame and its rule points formed there, as on the host."""
    c, e1, e2, nu = head[0:3], head[3:6], head[6:9], head[9:12]
    reach = CURVATURE_REACH * radius
    axes = jnp.stack([e1, e2, nu], axis=1)
    sums = jnp.zeros(5)
    for (tri, mask), rule, weights in (
        (inner, RULE_POINTS, RULE_WEIGHTS),
        (cut, FIT_POINTS, FIT_WEIGHTS),
    ):
        area = _cross_area(tri)[1] * mask
        q = jnp.einsum("kj,fjd->fkd", rule, (tri - c) @ axes)  # (F, points, e1 / e2 / nu)
        a = area[:, None] * jnp.asarray(weights)[None, :]
        sums = sums + fit_sums(q[..., 0], q[..., 1], q[..., 2], a, reach, xp=jnp)
    return paraboloid_curvature(sums)


def frame_of_surface(near, win, inner, cut, point, direction, reference, radius):
    """The patch frame (13,) = c, e1, e2, nu, k as a JAX function of the corner
    positions of the faces each step of :func:`place_frame` used
    (:func:`window_of_surface`, then :func:`curvature_of_surface` on ``inner`` and
    ``cut``)."""
    head = window_of_surface(near, win, point, direction, reference, radius)
    return jnp.concatenate([head, curvature_of_surface(inner, cut, head, radius)[None]])


def _along(jac, dirs):
    """(rows, P, 3): a Jacobian (rows, P, 3, 3) with respect to face corners taken
    along each corner's direction dirs (P, 3, 3)."""
    return jnp.einsum("tpcd,pcd->tpc", jac, dirs)


@kernel
def window_jacobian(near, win, point, direction, reference, radius):
    """(head (12,), d head / d near, d head / d win) of :func:`window_of_surface`; near
    and win are (corners, mask, directions (P, 3, 3)) triples, and each derivative
    (12, P, 3) is taken along each corner's direction. Compiled once per support
    size (:func:`padded_corners`), apart from the curvature fit's.

    The head depends on the corners through four numbers only: the window's last
    mean position along its normal, cw . nu (the centre moves along the line), and
    its vector area nvec (3: the normal). So the reverse pass over the window runs
    for those 4 rows, not the head's 12 (a third of the cost; on the bunny 0.4 s a
    patch), and the head's 12 x 4 derivative is the chain rule's other factor."""

    def sums(tn, tw):
        cw, nvec = window_sums((tn, near[1]), (tw, win[1]), point, direction, radius)
        nu = jax.lax.stop_gradient(nvec / jnp.linalg.norm(nvec))
        return jnp.concatenate([(cw @ nu)[None], nvec]), (cw, nu)

    o, pullback, (cw, nu) = jax.vjp(sums, near[0], win[0], has_aux=True)
    jn, jw = jax.vmap(pullback)(jnp.eye(4))

    def head_of(o):
        # cw moved along nu only: the head sees cw through (cw - point) . nu alone.
        return window_head(cw + (o[0] - cw @ nu) * nu, o[1:4], point, direction, reference)

    head, dh = head_of(o), jax.jacfwd(head_of)(o)  # (12,), (12, 4)
    # Along the corners' directions first, then the head's rows: the (12, P, 3, 3)
    # product in between was the largest array of the kernel (57 MB for a window of
    # most of the bunny).
    jn, jw = (jnp.einsum("to,opc->tpc", dh, _along(j, d)) for j, d in ((jn, near[2]), (jw, win[2])))
    return head, jn, jw


@kernel
def curvature_jacobian(inner, cut, head, radius):
    """(d k / d head (12,), d k / d inner (P, 3), d k / d cut (Q, 3)) of
    :func:`curvature_of_surface`, inner and cut (corners, mask, directions) triples,
    each derivative taken along each corner's direction."""

    def f(ti, tc, h):
        return curvature_of_surface((ti, inner[1]), (tc, cut[1]), h, radius)

    ji, jc, jh = jax.grad(f, argnums=(0, 1, 2))(inner[0], cut[0], head)
    return jh, jnp.einsum("pcd,pcd->pc", ji, inner[2]), jnp.einsum("pcd,pcd->pc", jc, cut[2])


def frame_jacobian(near, win, inner, cut, point, direction, reference, radius):
    """d frame / d corners of :func:`frame_of_surface`, each (13, P, 3) taken along the
    corners' directions: near, win, inner and cut are (corners, mask, directions)
    triples. The window and the curvature fit are differentiated apart and joined by
    the chain rule through the frame's head (few compiled shapes: one per support
    size)."""
    head, jn, jw = window_jacobian(near, win, point, direction, reference, radius)
    dk_head, ji, jc = curvature_jacobian(inner, cut, head, radius)
    return (
        jnp.concatenate([jn, jnp.einsum("t,tpc->pc", dk_head, jn)[None]]),
        jnp.concatenate([jw, jnp.einsum("t,tpc->pc", dk_head, jw)[None]]),
        jnp.concatenate([jnp.zeros((12,) + ji.shape), ji[None]]),
        jnp.concatenate([jnp.zeros((12,) + jc.shape), jc[None]]),
    )


SUPPORT_BUCKET = 1024


def support_size(n: int) -> int:
    """The padded length of a support of n faces: the least of ``SUPPORT_BUCKET`` x
    1, 1.5, 2, 3, 4, 6, ... at least n (padding under 50%, and few distinct compiled
    shapes: a patch's window can hold most of the mesh)."""
    return padded_count(n, SUPPORT_BUCKET)


def padded_support(idx):
    """(face ids (P,), mask (P,)) of faces ``idx`` padded to :func:`support_size` rows
    with masked copies of the first face."""
    n = support_size(max(1, len(idx)))
    full = np.full(n, idx[0] if len(idx) else 0, dtype=np.int64)
    full[: len(idx)] = idx
    mask = np.zeros(n)
    mask[: len(idx)] = 1.0
    return full, mask


def padded_corners(y, faces, idx):
    """(corners (P, 3, 3), mask (P,), face ids (P,)) of faces ``idx``
    (:func:`padded_support`)."""
    full, mask = padded_support(idx)
    return y[faces[full]], mask, full
