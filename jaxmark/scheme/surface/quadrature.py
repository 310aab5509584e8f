"""Sampling a patch by quadrature over the surface's own triangles (Section IV.C).

The paper samples u on a regular (l, xi) grid located by barycentric
coordinates (eqs 28-31); a grid point falls in one face or the next, so the
analysis jumps under tiny changes of the mesh. Here the coefficients are the
integral over the patch, computed on the actual triangles of the ORIGINAL
(normalized) surface with a 7-point degree-5 rule per face, every quantity
evaluated at each quadrature point p from its own position:

* u(p): the height of p over the patch's tangent plane, (p - c) . nu, from p's
  own position, not an interpolation of vertex values. The paper analyses the
  spheroidal height of eq. 28; on the surface that is even in the distance
  from the spheroid's equatorial plane, so a thin plate lying in it hardly
  changes u when moved along its normal (median |du/dz| 0.06 against |du/dx|
  0.84), and wherever the surface is steep to the spheroid u follows the
  normal displacement weakly. The height along the patch normal follows every
  normal displacement with gain n . nu, about 1, whatever the patch's place and
  orientation (the reasons and figures: ``docs/design.md``);
* (X, Y)(p): the chart of :mod:`jaxmark.scheme.charts`, and the chart's area
  element at p, the signed area of the image of the face's tangent plane
  (two forward-mode derivatives of the chart along the face's edges);
* phi = pi/2 (1 - l/L_M), lambda = xi (eqs 32-34): the measure dOmega =
  cos(phi) dphi dlambda is J(l) dX dY, J(l) = (pi / 2 L_M) sin(pi l / 2 L_M) / l;
* the function analysed is tau(l) (u - u_bar): tau a cos^2 taper over the last
  ``width`` of L_M (a face crossing the border enters smoothly), u_bar the
  tau-weighted mean of u (so the taper makes no spurious zonal coefficients).

The coefficients are then a smooth function of the vertex positions and of the
patch frame, the same for any tessellation of the same surface up to the
quadrature error. That error is held below the lattice's tolerance whatever the
mesh's resolution: a face longer than ``MAX_EDGE`` L_M is integrated over its
midpoint subdivision (levels by face, :func:`refinement`), the same piecewise
linear surface, and a face that meets the taper's band over sub-faces of half the
band (``TAPER_EDGE``; the errors with and without them: ``docs/measurements.md``).

The basis is factorized, e_nm = Q_nk(t) s^k trig(k lam) (t = sin phi,
s = cos phi, k = |m|), Q_nk a polynomial in t^2 expanded in shifted Legendre
polynomials, so that a rule point costs one small matrix
product instead of 90 basis values (the tables of :mod:`jaxmark.scheme.sampling`).
"""

from __future__ import annotations

from functools import partial

import jax
import jax.numpy as jnp
import numpy as np
import scipy.sparse as sp

from jaxmark.kernel_cache import kernel
from jaxmark.scheme.sampling import (
    RULE_POINTS,
    RULE_WEIGHTS,
    PatchMap,
    basis_columns,
    basis_point,
    coefficients_from_sums,
    factor_tables,
    point_moments,
    point_weight,
    sub_triangles,
)
from jaxmark.scheme.surface.charts import chart_xy, chart_xy_jax

FACE_CHUNK = 4096
JET_CHUNK = 512
"""Faces per call of :func:`face_jet`: small patches are padded less (the derivatives need
not follow the coefficients' own chunks, :data:`FACE_CHUNK`, which fix their bits)."""
MAX_EDGE = 0.1
MAX_LEVEL = 3
TAPER_EDGE = 0.5
"""A face that meets the taper's band ((1 - width) L_M <= l <= L_M) is integrated over
sub-faces of at most TAPER_EDGE times the band's width (at most ``TAPER_LEVEL``
levels): the cos^2 taper falls from 1 to 0 across one face of ``MAX_EDGE`` L_M and its
second derivative jumps at both ends of the band, so that the 7-point rule's error
there was what a new tessellation changed. Under midpoint subdivision of the identical
zoo tube, hemisphere, components and plate (one key each) D_L went from 0.9970-0.9985
to 0.9999-1.0; against a fine reference quadrature the coefficients' error fell
about tenfold (tube, coarse, fandisk: median 2.5-7.6e-5 of the patch's rms to
4.3-6.2e-6) for twice the sub-faces (``results/surface/midpoint/``)."""
TAPER_LEVEL = 3
JET_TAPER_LEVEL = 0
"""The taper-band level of the embedder's derivative maps (:func:`patch_derivatives`):
the band is not refined there. The maps only steer the closed loop's Gauss-Newton
steps, which the blind re-analysis (on the full quadrature) checks; on the bunny,
fandisk, tube and coarse sphere (3 keys each) the embeddings took the same
iterations with the band unrefined in the maps (one tube key 10 -> 9), MRMS within
0.5%; a set of maps 24-49% cheaper, an embedding 5-30%
(``benchmarks/results/surface/speed/session21/``)."""


def _levels(longest, edge):
    """The least level that makes sub-edges of faces with longest edge ``longest`` at
    most ``edge`` long."""
    return np.ceil(np.log2(np.maximum(longest / edge, 1.0)) - 1e-12)


def refinement(xs: np.ndarray, frame, width: float, taper_level: int = TAPER_LEVEL) -> np.ndarray:
    """Per face (corners xs (F, 3, 3)) the subdivision level its quadrature takes: the
    least that makes every sub-edge at most ``MAX_EDGE`` L_M (at most ``MAX_LEVEL``),
    and on a face that may meet the taper's band (its corners' chart distances, the
    face's half longest edge below the least, reach into the band) at most
    ``TAPER_EDGE`` times the band's width (at most ``taper_level``, by default
    ``TAPER_LEVEL``)."""
    radius = frame.radius
    longest = np.max(np.linalg.norm(xs - np.roll(xs, 1, axis=1), axis=2), axis=1)
    level = np.minimum(_levels(longest, MAX_EDGE * radius), MAX_LEVEL)
    xy = chart_xy(xs.reshape(-1, 3), frame.centre, frame.e1, frame.e2, frame.normal,
                  frame.curvature)  # fmt: skip
    l = np.hypot(xy[:, 0], xy[:, 1]).reshape(-1, 3)
    band = (l.max(axis=1) >= (1.0 - width) * radius) & (l.min(axis=1) - 0.5 * longest <= radius)
    fine = np.minimum(_levels(longest, TAPER_EDGE * width * radius), taper_level)
    return np.where(band, np.maximum(level, fine), level).astype(np.int64)


def refine(xs: np.ndarray, frame, width: float, taper_level: int = TAPER_LEVEL):
    """The quadrature's faces: (corners (S, 3, 3), parent face (S,), barycentric
    corners (S, 3, 3)) of every face of xs subdivided to its :func:`refinement` level,
    the faces of level 0 first, in their order (so that a mesh fine enough for the
    rule is integrated exactly as without this step)."""
    levels = refinement(xs, frame, width, taper_level)
    out, parent, bary = [], [], []
    for level in np.unique(levels):
        idx = np.flatnonzero(levels == level)
        b = sub_triangles(int(level))
        out.append(np.einsum("sji,fid->fsjd", b, xs[idx]).reshape(-1, 3, 3))
        parent.append(np.repeat(idx, len(b)))
        bary.append(np.broadcast_to(b, (len(idx),) + b.shape).reshape(-1, 3, 3))
    return np.concatenate(out), np.concatenate(parent), np.concatenate(bary)


def _point(beta, xs, frame, width):
    """At rule point beta of every face (corners xs (F, 3, 3)): the weight w (F,)
    (chart area element * J(l) * taper, zero from l >= L_M), the height u (F,), the chart
    point q (F, 2) and x = pi l / 2 L_M."""
    c, e1, e2, nu, k, radius = frame[0:3], frame[3:6], frame[6:9], frame[9:12], frame[12], frame[13]
    p = beta[0] * xs[:, 0] + beta[1] * xs[:, 1] + beta[2] * xs[:, 2]

    def chart(y):
        return chart_xy_jax(y, c, e1, e2, nu, k)

    q, j1 = jax.jvp(chart, (p,), (xs[:, 1] - xs[:, 0],))
    _, j2 = jax.jvp(chart, (p,), (xs[:, 2] - xs[:, 0],))
    area = 0.5 * (j1[:, 0] * j2[:, 1] - j1[:, 1] * j2[:, 0])
    u = (p - c) @ nu
    l, x, w = point_weight(q, area, 1.0, radius, width)
    return w, u, q, l, jnp.minimum(x, 0.5 * np.pi)


@partial(kernel, static_argnums=(2,))
def _rule_points(xs, frame, width):
    """The rule points of one chunk of faces (corners xs (F, 3, 3)), as
    :func:`~jaxmark.scheme.sampling.point_moments` takes them: the weight, the height
    and the basis' numbers ((7 F,) each, rule point by rule point)."""
    out = []
    for beta, weight in zip(RULE_POINTS, RULE_WEIGHTS, strict=True):
        w, u, q, l, x = _point(beta, xs, frame, width)
        out.append((w * weight, u, *basis_point(q, l, x)))
    return tuple(jnp.concatenate(t) for t in zip(*out, strict=True))


def face_sums(xs, frame, coef, trig_col, n_max, width):
    """The quadrature of one chunk of faces, reduced to four sums: two kernels, the
    rule points (:func:`_rule_points`) and their moments
    (:func:`~jaxmark.scheme.sampling.point_moments`; why two: its docstring).

    Args:
        xs: (F, 3, 3) corner positions in the normalized frame (padding faces:
            all corners at one point outside the patch).
        frame: (14,) c, e1, e2, nu, k, L_M. coef, trig_col: :func:`factor_tables`.
        n_max: N_H. width: the taper's share of L_M.

    Returns:
        (s_eu (r,), s_e (r,), s_wu (), s_w ()): sums over the quadrature points of
        w e u, w e, w u and w; the coefficients are (s_eu - s_e s_wu / s_w) / 2 pi
        summed over chunks.
    """
    return point_moments(*_rule_points(xs, frame, float(width)), coef, trig_col, n_max)


def face_jet(xs, tangents, frame, ubar, coef, trig_col, n_max, width):
    """The derivatives of one chunk's quadrature, in one pass over its rule points.

    The integrand at a rule point depends on the vertices and on the patch frame
    only through four scalars: the weight w, the height u and the chart point q.
    Their tangents (3 vertex directions per face, 13 frame entries) are cheap; the
    basis, the costly part, depends on q alone, so its derivative is taken in the
    two directions of q and the chain rule is applied to it (forward mode through
    the basis in every direction cost 5-8x more). With the patch's mean height ubar
    given (:func:`face_sums`, a first pass), the two sums the coefficients take,
    s_eu - ubar s_e = sum e w (u - ubar), are differentiated as one. Two kernels,
    for the reason :func:`~jaxmark.scheme.sampling.point_moments` gives: the rule
    points' scalars, their tangents and the basis' numbers (:func:`_jet_points`),
    then the basis and the sums (:func:`_jet_sums`).

    Args:
        xs: (F, 3, 3) corners; tangents: (F, 3, 3, 3), tangents[:, i] the motion of
            the three corners when vertex i of the face's parent moves along its
            direction (see :func:`patch_derivatives`); ubar: the patch's mean height
            s_wu / s_w; frame, coef, trig_col, n_max, width: as :func:`face_sums`.

    Returns:
        per face: (d h (F, 3, r), d wu (F, 3), d w (F, 3)), h = e w (u - ubar), the
        derivatives of each face's terms along its three vertex directions (ubar held);
        frame: (d h (r, 13), d s_wu (13,), d s_w (13,)), the same of the chunk's sums
        with respect to c, e1, e2, nu, k.
    """
    numbers, weights, (wu_d, w_d, ds_wu, ds_w) = _jet_points(
        xs, tangents, frame, ubar, float(width)
    )
    h_d, d_h = _jet_sums(numbers, weights, coef, trig_col, n_max)
    return (h_d, wu_d, w_d), (d_h, ds_wu, ds_w)


@partial(kernel, static_argnums=(4,))
def _jet_points(xs, tangents, frame, ubar, width):
    """:func:`face_jet`'s first kernel. Per rule point (stacked on a leading axis of 7):
    the basis' numbers (y, Re z, Im z) and their derivatives along q_x and q_y, (3, F)
    and (2, 3, F); the weights the basis and its two derivatives take in each face's
    three vertex directions (3, 3, F) and in the frame's 13 (3, 13, F). And the sums
    that need no basis: d wu (F, 3), d w (F, 3), d s_wu (13,), d s_w (13,)."""
    head, tail = frame[:13], frame[13:]
    radius = frame[13]
    t_vert = jnp.moveaxis(tangents, 1, 0)  # (3, F, 3, 3)
    wu_d, w_d = 0.0, 0.0
    ds_wu, ds_w = 0.0, 0.0
    numbers, weights = [], []

    def basis_numbers(q):
        l = jnp.hypot(q[:, 0], q[:, 1])
        return jnp.stack(basis_point(q, l, jnp.minimum(0.5 * np.pi * l / radius, 0.5 * np.pi)))

    for k in range(len(RULE_WEIGHTS)):

        def scalars(y, h, beta=RULE_POINTS[k], rw=RULE_WEIGHTS[k]):
            w, u, q, _, _ = _point(beta, y, jnp.concatenate([h, tail]), width)
            return w * rw, u, q

        # One linearization per argument: a joint one would carry the other's zero
        # tangents through every operation (XLA cannot drop a product with zeros).
        (w, u, q), lin_x = jax.linearize(lambda y, f=scalars: f(y, head), xs)
        _, lin_h = jax.linearize(lambda h, f=scalars: f(xs, h), head)
        dw_v, du_v, dq_v = jax.vmap(lin_x)(t_vert)  # (3, F, ..)
        dw_f, du_f, dq_f = jax.vmap(lin_h)(jnp.eye(13))
        nums, dq = jax.linearize(basis_numbers, q)
        d_nums = jnp.stack([dq(jnp.broadcast_to(e, q.shape)) for e in jnp.eye(2)])  # (2, 3, F)
        wc = w * (u - ubar)
        # Along q_x, q_y and as the basis itself, per direction.
        vert = jnp.stack([dq_v[..., 0] * wc, dq_v[..., 1] * wc, dw_v * (u - ubar) + w * du_v])
        fr = jnp.stack([dq_f[..., 0] * wc, dq_f[..., 1] * wc, dw_f * (u - ubar) + w * du_f])
        numbers.append((nums, d_nums))
        weights.append((vert, fr))
        wu_d = wu_d + dw_v * u + w * du_v
        w_d = w_d + dw_v
        ds_wu = ds_wu + (dw_f * u + w * du_f).sum(axis=1)
        ds_w = ds_w + dw_f.sum(axis=1)
    stack = [jnp.stack(t) for t in zip(*numbers, strict=True)]
    return stack, [jnp.stack(t) for t in zip(*weights, strict=True)], (wu_d.T, w_d.T, ds_wu, ds_w)


@partial(kernel, static_argnums=(4,))
def _jet_sums(numbers, weights, coef, trig_col, n_max):
    """:func:`face_jet`'s second kernel: the basis and its derivatives along q at
    every rule point from :func:`_jet_points`' numbers, summed with its weights:
    (d h (F, 3, r), d h of the frame (r, 13))."""
    (nums, d_nums), (vert, fr) = numbers, weights
    n_even = coef.shape[0]
    r = coef.shape[1]
    h_d, d_h = jnp.zeros((3, nums.shape[2], r)), jnp.zeros((13, r))
    for k in range(nums.shape[0]):
        (pj, g), blin = jax.linearize(lambda n: basis_columns(*n, n_even, n_max), nums[k])
        dpj, dg = jax.vmap(blin)(d_nums[k])  # (2, F, n_even), (2, F, 2 n_max + 1)
        # The basis at each point (F, r) and its derivatives along q (2, F, r).
        pc, gc = pj @ coef, g[:, trig_col]
        basis = pc * gc
        bx = (dpj[0] @ coef) * gc + pc * dg[0][:, trig_col]
        by = (dpj[1] @ coef) * gc + pc * dg[1][:, trig_col]
        a, b, c = fr[k]  # (13, F) each: the frame's 13 directions, matrix products
        d_h = d_h + a @ bx + b @ by + c @ basis
        a, b, c = vert[k]  # (3, F) each: each face's terms along its vertex directions
        h_d = h_d + a[..., None] * bx + b[..., None] * by + c[..., None] * basis
    return jnp.moveaxis(h_d, 0, 1), d_h.T


def _chunks(xs_all, frame, size=FACE_CHUNK):
    """Corners padded to whole chunks of ``size`` faces; padding faces collapse to a
    point at 2 L_M from the centre (zero area, outside the patch, away from the chart's
    origin where its derivatives grow without bound)."""
    n_f = len(xs_all)
    n_pad = max(1, -(-n_f // size)) * size
    xs = np.empty((n_pad, 3, 3))
    xs[:n_f] = xs_all
    xs[n_f:] = frame.centre + 2.0 * frame.radius * frame.e1
    return xs, n_pad


def frame_vector(frame) -> np.ndarray:
    """A PatchFrame as the (14,) array the kernels take."""
    return np.concatenate(
        [frame.centre, frame.e1, frame.e2, frame.normal, [frame.curvature, frame.radius]]
    )


def patch_coefficients(xs_all, frame, n_max: int, width: float) -> np.ndarray:
    """The patch's analysed coefficients (r,) from its faces' corners (F, 3, 3),
    summed over fixed-size chunks in a fixed order (bit-reproducible)."""
    xs, n_pad = _chunks(refine(xs_all, frame, width)[0], frame)
    coef, trig_col = (jax.device_put(t) for t in factor_tables(n_max))
    fv = jax.device_put(frame_vector(frame))
    parts = [
        face_sums(jax.device_put(xs[i : i + FACE_CHUNK]), fv, coef, trig_col, n_max, float(width))
        for i in range(0, n_pad, FACE_CHUNK)
    ]
    return coefficients_from_sums(parts)


def patch_derivatives(
    x, faces, patch, dirs, frame, n_max: int, width: float, taper_level: int = TAPER_LEVEL
):
    """The derivatives of a patch's coefficients: (:class:`PatchMap` with respect to
    the motion of its vertices along ``dirs``, the patch frame held; (r, 13) with
    respect to the frame's c, e1, e2, nu, k). ``x`` (n, 3) normalized positions,
    ``faces`` (m, 3), ``patch`` the patch's face indices, ``dirs`` (n, 3) the
    direction each vertex moves along. Two quadrature passes: the sums
    (:func:`face_sums`, for the mean height), then their derivatives (:func:`face_jet`).
    ``taper_level``: the quadrature's taper-band refinement (:func:`refinement`); the
    default is the coefficients' own, so that these are their exact derivatives; the
    embedder takes ``JET_TAPER_LEVEL``."""
    f = faces[patch]
    sub, parent, bary = refine(x[f], frame, width, taper_level)
    xs, n_pad = _chunks(sub, frame, JET_CHUNK)
    corners = f[parent]  # (S, 3): the vertices whose motion moves each sub-face
    # tangents[s, i, j]: corner j of sub-face s moves by bary[s, j, i] d_i (exact zeros
    # off a face's own corner, so that an unrefined face sees what it always did).
    share = bary.transpose(0, 2, 1)[..., None]
    ds = np.zeros((n_pad, 3, 3, 3))
    ds[: len(sub)] = np.where(share == 0.0, 0.0, share * dirs[corners][:, :, None, :])
    coef, trig_col = (jax.device_put(t) for t in factor_tables(n_max))
    fv = jax.device_put(frame_vector(frame))
    chunks = [jax.device_put(xs[i : i + JET_CHUNK]) for i in range(0, n_pad, JET_CHUNK)]
    parts = [face_sums(xc, fv, coef, trig_col, n_max, float(width)) for xc in chunks]
    _, s_e, s_wu, s_w = (sum(np.asarray(p_[j]) for p_ in parts) for j in range(4))
    ubar = s_wu / s_w
    # Each sub-face corner's derivative goes to its vertex: a sparse sum (columns x 3 S),
    # applied chunk by chunk as the chunks' jets come back (np.add.at over the whole
    # (3 S, r) array took 1 s of the igea's 19 s set of maps).
    columns, inv = np.unique(corners.ravel(), return_inverse=True)
    n_s = len(sub)
    scatter = sp.csc_matrix(
        (np.ones(3 * n_s), (inv, np.arange(3 * n_s))), shape=(len(columns), 3 * n_s)
    )
    jets = [
        face_jet(xc, jax.device_put(ds[k * JET_CHUNK : (k + 1) * JET_CHUNK]), fv, ubar, coef,
                 trig_col, n_max, float(width))
        for k, xc in enumerate(chunks)
    ]  # fmt: skip
    d_frame, mat, d_ubar = None, 0.0, 0.0
    for k, (pf, dfr) in enumerate(jets):
        dfr = [np.asarray(t) for t in dfr]
        d_frame = dfr if d_frame is None else [a + b for a, b in zip(d_frame, dfr, strict=True)]
        lo, hi = k * JET_CHUNK, min((k + 1) * JET_CHUNK, n_s)
        if hi <= lo:
            continue
        d_h, d_wu, d_w = (np.asarray(t)[: hi - lo] for t in pf)
        part = scatter[:, 3 * lo : 3 * hi]
        mat = mat + part @ d_h.reshape(-1, d_h.shape[-1])
        # d ubar = (d s_wu - ubar d s_w) / s_w, summed onto the vertices the same way.
        d_ubar = d_ubar + part @ ((d_wu - ubar * d_w) / s_w).ravel()
    # d coeffs = (d (s_eu - ubar s_e) - s_e d ubar) / 2 pi.
    mat = (mat - np.outer(d_ubar, s_e)) / (2 * np.pi)
    f_h, f_wu, f_w = d_frame
    f_ubar = (f_wu - ubar * f_w) / s_w
    sens = (f_h - np.outer(s_e, f_ubar)) / (2 * np.pi)
    return PatchMap(columns=columns, matrix=np.ascontiguousarray(mat.T)), sens


def patch_map(
    x, faces, patch, dirs, frame, n_max: int, width: float, taper_level: int = TAPER_LEVEL
) -> PatchMap:
    """The :class:`PatchMap` of :func:`patch_derivatives` alone."""
    return patch_derivatives(x, faces, patch, dirs, frame, n_max, width, taper_level)[0]
