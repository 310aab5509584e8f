"""Sampling a patch by quadrature over the mesh's own faces (Sections IV.B-C).

The paper samples u on a regular (l, xi) grid located by barycentric
coordinates (eqs 28-31). Grid sampling makes the analysis jump under tiny
changes of the mesh (a grid point falls in one face or the next; points no face
contains), so that embedding and blind detection cannot agree. Here the
analysis integrates over the faces instead:

* u (the spheroidal height of the ORIGINAL normalized mesh, eq. 28) is taken
  as linear inside each face, in the patch's parameter plane
  (X, Y) = l (cos xi, sin xi) built on the smoothed mesh;
* the map to the reference spheroid, phi = pi/2 (1 - l/L_M), lambda = xi
  (eqs 32-34), turns the measure dOmega = cos(phi) dphi dlambda into
  J(l) dX dY with J(l) = (pi / 2 L_M) sin(pi l / 2 L_M) / l, smooth at the
  centre (J -> pi^2 / 4 L_M^2);
* each face is integrated with a fixed 7-point degree-5 rule (Radon);
* the function analysed is tau(l) (u - u_bar), with tau a cos^2 taper over the
  last ``taper`` fraction of L_M (so that a face crossing the border enters
  the integral smoothly) and u_bar the tau-weighted mean of u over the patch
  (so that the taper does not turn the large mean height into spurious
  zonal coefficients); the mirrored function (eq. 38) is continuous.

With the chart fixed, the coefficients are then EXACTLY linear in the
vertices' u: ``coeffs = B @ u`` with B a small dense matrix over the patch's
vertices, which the embedder inverts exactly. The DC coefficient of
tau (u - u_bar) is zero by construction and is not a row of B.
"""

from __future__ import annotations

from functools import partial
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import scipy.sparse as sp

from jaxmark.kernel_cache import kernel
from jaxmark.scheme.keys import watermark_mask
from jaxmark.spheroidal.legendre import assoc_legendre_unrolled, degrees_orders

# Radon's 7-point degree-5 rule on the triangle: barycentric points and weights
# (weights sum to 1; multiply by the triangle's area).
_A = (6.0 - np.sqrt(15.0)) / 21.0
_B = (6.0 + np.sqrt(15.0)) / 21.0
_WA = (155.0 - np.sqrt(15.0)) / 1200.0
_WB = (155.0 + np.sqrt(15.0)) / 1200.0
RULE_POINTS = np.array(
    [
        [1 / 3, 1 / 3, 1 / 3],
        [1 - 2 * _A, _A, _A],
        [_A, 1 - 2 * _A, _A],
        [_A, _A, 1 - 2 * _A],
        [1 - 2 * _B, _B, _B],
        [_B, 1 - 2 * _B, _B],
        [_B, _B, 1 - 2 * _B],
    ]
)
RULE_WEIGHTS = np.array([9 / 40, _WA, _WA, _WA, _WB, _WB, _WB])


def sub_triangles(level: int) -> np.ndarray:
    """(4^level, 3, 3): barycentric coordinates B[s, j] of corner j of sub-triangle s
    of a triangle's ``level``-fold midpoint subdivision (corner j = sum_i B[s, j, i] x_i)."""
    b = np.eye(3)[None]
    for _ in range(level):
        a, c, d = b[:, 0], b[:, 1], b[:, 2]
        ac, cd, da = (a + c) / 2, (c + d) / 2, (d + a) / 2
        b = np.concatenate(
            [np.stack(t, 1) for t in ((a, ac, da), (ac, c, cd), (da, cd, d), (ac, cd, da))]
        )
    return b


def composite_rule(level: int) -> tuple[np.ndarray, np.ndarray]:
    """(points (7 4^level, 3), weights) of the 7-point rule applied to each sub-triangle
    of the ``level``-fold midpoint subdivision, as one rule on the whole triangle
    (barycentric points; the weights sum to 1)."""
    sub = sub_triangles(level)
    points = np.einsum("kj,sji->ski", RULE_POINTS, sub).reshape(-1, 3)
    weights = np.tile(RULE_WEIGHTS, len(sub)) / len(sub)
    return points, weights


def analysed_indices(n_max: int) -> np.ndarray:
    """Flat indices (n*n + n + m) of the coefficients a patch carries: n >= 1, n + m even
    (where :func:`jaxmark.scheme.keys.watermark_mask` is True)."""
    return np.flatnonzero(watermark_mask(n_max))


def _like(l, y):
    """``y`` as a numpy array when ``l`` is one (a numpy caller gets numpy back)."""
    return np.asarray(y) if isinstance(l, np.ndarray) else y


def taper(l, radius, width):
    """cos^2 taper: 1 up to (1 - width) L_M, 0 from L_M on. One JAX implementation for
    the kernels (traced ``l``) and for numpy callers (numpy in, numpy out)."""
    s = jnp.clip((l / radius - (1.0 - width)) / width, 0.0, 1.0)
    return _like(l, jnp.cos(0.5 * np.pi * s) ** 2)


def jacobian(l, radius):
    """J(l) = (pi / 2 L) sin(pi l / 2 L) / l, the density of dOmega in the (X, Y) plane,
    smooth at l = 0 (J = pi^2 / 4 L^2). JAX, numpy in and numpy out as :func:`taper`."""
    x = 0.5 * np.pi * l / radius
    safe = jnp.where(x > 1e-8, x, 1.0)
    sinc = jnp.where(x > 1e-8, jnp.sin(safe) / safe, 1.0 - x * x / 6.0)
    return _like(l, (0.5 * np.pi / radius) ** 2 * sinc)


@partial(kernel, static_argnums=(2,))
def analysed_basis(lam, phi, n_max):
    """e_nm(lam, phi) (p, r) for the analysed coefficients only (n >= 1, n + m even),
    in the order of :func:`analysed_indices`.

    The same 4pi-normalized functions as :func:`jaxmark.spheroidal.legendre.real_harmonics`
    (a test holds them together), by the same recursion unrolled over (n, m)
    (:func:`jaxmark.spheroidal.legendre.assoc_legendre_unrolled`), so that XLA fuses
    it into one pass over the points and computes no column it does not return.
    """
    t = jnp.sin(phi)
    s = jnp.cos(phi)
    cos_m = [jnp.ones_like(lam)] + [jnp.cos(m * lam) for m in range(1, n_max + 1)]
    sin_m = [jnp.zeros_like(lam)] + [jnp.sin(m * lam) for m in range(1, n_max + 1)]
    p = assoc_legendre_unrolled(t, s, n_max)
    cols = []
    for n in range(1, n_max + 1):
        for m in range(-n, n + 1):
            if (n + m) % 2:
                continue
            k = abs(m)  # the sectoral seeds already carry the sqrt(2) of m > 0
            cols.append(p[(n, k)] * (cos_m[k] if m >= 0 else sin_m[k]))
    return jnp.stack(cols, axis=-1)


BASIS_CHUNK = 16384


def basis_at(lam: np.ndarray, phi: np.ndarray, n_max: int) -> np.ndarray:
    """:func:`analysed_basis` at the points (p, r), evaluated in fixed-size chunks of
    ``BASIS_CHUNK`` points (the last one zero-padded), so that jit compiles once
    per ``n_max``, whatever the patch sizes (a per-patch length would make each new
    length a fresh compilation inside warm embeddings)."""
    p = len(lam)
    n_chunks = max(1, -(-p // BASIS_CHUNK))
    lp = np.zeros(n_chunks * BASIS_CHUNK)
    fp = np.zeros(n_chunks * BASIS_CHUNK)
    lp[:p], fp[:p] = lam, phi
    parts = [
        analysed_basis(lp[i : i + BASIS_CHUNK], fp[i : i + BASIS_CHUNK], n_max)
        for i in range(0, n_chunks * BASIS_CHUNK, BASIS_CHUNK)
    ]  # fmt: skip
    return np.concatenate([np.asarray(b) for b in parts])[:p]


class PatchMap(NamedTuple):
    """The linear analysis of one patch: coeffs[rows] = matrix @ u[columns].

    columns: (c,) vertex indices (of the analysed real vertices);
    matrix: (r, c) dense, r = len(analysed_indices(n_max)).
    """

    columns: np.ndarray
    matrix: np.ndarray

    def terms(self) -> tuple:
        """The map as terms (columns, left, right), B = sum of left @ right over each
        term's columns (left None: the identity); see :class:`FramedMap`."""
        return ((self.columns, None, self.matrix),)


class FramedMap(NamedTuple):
    """A patch map that also runs through the patch's frame: B = D + G T, D (r, c_d)
    the quadrature's own derivative on ``direct_columns`` (the patch's vertices) and
    G (r, f) T (f, c_t) the chain rule through the f frame entries, T on
    ``frame_columns`` (the frame's window: much of the mesh). Stored in this form,
    the frame's part costs f = 13 rows per vertex, not r (about 90): dense, the
    maps and the step's Gram matrix grew with r times the window's vertices
    (``GramSolver`` 4.4 s of a 41.5 s embedding at 100k vertices). ``columns`` and
    ``matrix`` give the dense form of :class:`PatchMap` where it is asked for."""

    direct_columns: np.ndarray
    direct: np.ndarray
    frame_columns: np.ndarray
    g: np.ndarray
    tu: np.ndarray

    @property
    def columns(self) -> np.ndarray:
        return np.union1d(self.direct_columns, self.frame_columns)

    @property
    def matrix(self) -> np.ndarray:
        cols = self.columns
        mat = np.zeros((self.direct.shape[0], len(cols)))
        mat[:, np.searchsorted(cols, self.direct_columns)] += self.direct
        mat[:, np.searchsorted(cols, self.frame_columns)] += self.g @ self.tu
        return mat

    def terms(self) -> tuple:
        """(direct_columns, None, D) and (frame_columns, G, T): see :meth:`PatchMap.terms`."""
        return ((self.direct_columns, None, self.direct), (self.frame_columns, self.g, self.tu))


def patch_map_reference(
    chart, faces: np.ndarray, lift: sp.csr_matrix, n_max: int, width: float
) -> PatchMap:
    """Assemble the patch's B (see module docstring), the plain way: the basis at
    every quadrature point, then a sparse interpolation matrix. The reference
    that :func:`patch_map` is tested against.

    ``faces`` index the filled analysis mesh; ``lift`` (n_filled, n_real) maps the
    real vertices' values to the filled mesh (fan centres are loop means), and
    B is returned over the real vertices.
    """
    f = faces[chart.faces]
    p = chart.xy[f]  # (F, 3, 2)
    a_xy = 0.5 * (
        (p[:, 1, 0] - p[:, 0, 0]) * (p[:, 2, 1] - p[:, 0, 1])
        - (p[:, 2, 0] - p[:, 0, 0]) * (p[:, 1, 1] - p[:, 0, 1])
    )
    q = np.einsum("kj,fjd->fkd", RULE_POINTS, p)  # (F, 7, 2)
    lq = np.hypot(q[..., 0], q[..., 1])
    xi = np.mod(np.arctan2(q[..., 1], q[..., 0]), 2 * np.pi)
    radius = chart.radius
    jac, tau = jacobian(lq, radius), taper(lq, radius, width)
    w = a_xy[:, None] * RULE_WEIGHTS[None, :] * jac * tau
    w = np.where(lq < radius, w, 0.0).ravel()
    keep = w != 0.0
    phi = 0.5 * np.pi * (1.0 - lq.ravel()[keep] / radius)
    e = basis_at(xi.ravel()[keep], phi, n_max) * w[keep, None]  # (P, r)
    # Interpolation of vertex values at the kept points: (P, n_filled), 3 per row.
    n_pts = f.shape[0] * 7
    pt_rows = np.repeat(np.arange(n_pts), 3)
    pt_cols = np.repeat(f, 7, axis=0).ravel()
    pt_vals = np.tile(RULE_POINTS, (f.shape[0], 1)).ravel()
    interp = sp.csr_matrix((pt_vals, (pt_rows, pt_cols)), shape=(n_pts, lift.shape[0]))[keep]
    interp = (interp @ lift).tocsc()  # (P, n_real)
    columns = np.flatnonzero(interp.getnnz(axis=0))
    interp = interp[:, columns]
    wk = w[keep]
    b = np.asarray((interp.T @ e).T) / (2 * np.pi)  # (r, c)
    mean_row = np.asarray(interp.T @ wk).ravel() / wk.sum()  # u_bar = mean_row @ u
    b0 = e.sum(axis=0) / (2 * np.pi)  # coefficients of the constant 1
    return PatchMap(columns=columns, matrix=b - np.outer(b0, mean_row))


FACE_CHUNK = 4096


def _signed_area(p0, p1, p2):
    """Signed parameter-plane area (F,) of faces with corners p0, p1, p2 (F, 2)."""
    return 0.5 * (
        (p1[:, 0] - p0[:, 0]) * (p2[:, 1] - p0[:, 1])
        - (p2[:, 0] - p0[:, 0]) * (p1[:, 1] - p0[:, 1])
    )


def point_weight(q, a_xy, weight, radius, width):
    """At one rule point q (F, 2) of every face: l = |q|, x = pi l / 2 L_M and the
    quadrature weight w = area * rule weight * J(l) * taper(l), zero from l >= L_M on."""
    lq = jnp.hypot(q[:, 0], q[:, 1])
    x = 0.5 * np.pi * lq / radius
    jac, tau = jacobian(lq, radius), taper(lq, radius, width)
    return lq, x, jnp.where(lq < radius, a_xy * weight * jac * tau, 0.0)


@partial(kernel, static_argnums=(2, 3))
def corner_moments(xy, radius, n_max, width):
    """Per face corner, the weighted basis moments of the face quadrature.

    Args:
        xy: (F, 3, 2) parameter-plane corners of F faces (padding faces: all zero).
        radius: L_M.
        n_max: N_H (static). width: the taper's share of L_M (static).

    Returns:
        (moments (F, 3, r), weights (F, 3)): for corner i of face f,
        sum_k beta_ki w_fk e(q_fk) and sum_k beta_ki w_fk, with q_fk the rule's
        points, beta their barycentric coordinates and w_fk = area * rule weight
        * J(l) * taper(l) (zero from l >= L_M on). Summing a vertex's corners
        gives its column of B; the seven points are visited one at a time so
        that XLA fuses the basis, the weights and the accumulation into one pass
        and never stores a per-point basis.
    """
    p0, p1, p2 = xy[:, 0], xy[:, 1], xy[:, 2]
    a_xy = _signed_area(p0, p1, p2)
    r = len(analysed_indices(n_max))
    points = jnp.asarray(RULE_POINTS)
    weights = jnp.asarray(RULE_WEIGHTS)

    def point(k, carry):
        mom, wsum = carry
        beta = points[k]
        q = beta[0] * p0 + beta[1] * p1 + beta[2] * p2
        xi = jnp.mod(jnp.arctan2(q[:, 1], q[:, 0]), 2 * np.pi)
        lq, _, w = point_weight(q, a_xy, weights[k], radius, width)
        phi = 0.5 * np.pi * (1.0 - jnp.minimum(lq, radius) / radius)
        e = analysed_basis(xi, phi, n_max) * w[:, None]  # (F, r)
        return mom + beta[None, :, None] * e[:, None, :], wsum + beta[None, :] * w[:, None]

    # Unrolled over the seven points (a Python loop): XLA then fuses each point's
    # basis into the accumulation. lax.fori_loop compiles faster but runs slower
    # (docs/measurements.md), and compilation happens once per process and N_H.
    carry = (jnp.zeros((xy.shape[0], 3, r)), jnp.zeros((xy.shape[0], 3)))
    for k in range(len(RULE_WEIGHTS)):
        carry = point(k, carry)
    mom, wsum = carry
    return mom, wsum


COEF_CHUNK = 4096


def shifted_legendre(x, n_terms):
    """P_0..P_{n_terms-1} at x (Bonnet's recursion), stacked on the last axis."""
    out = [jnp.ones_like(x), x]
    for j in range(1, n_terms - 1):
        out.append(((2 * j + 1) * x * out[j] - j * out[j - 1]) / (j + 1))
    return jnp.stack(out[:n_terms], axis=-1)


def _factor_tables(n_max: int):
    """The factorized basis: e_nm(lam, phi) = Q_nk(t) s^k trig(k lam), k = |m|,
    t = sin(phi), s = cos(phi), with Q_nk even in t; Q_nk(t) = sum_j C[j, i]
    P_j(2 t^2 - 1) (shifted Legendre polynomials of t^2, well conditioned on
    [0, 1]). Returns C (n_max // 2 + 1, r) and, per analysed coefficient i, the
    column of (s^k cos k lam, s^k sin k lam) it takes (in the order
    [cos 0, cos 1, sin 1, ..., cos n_max, sin n_max])."""
    n, m = degrees_orders(n_max)
    rows = analysed_indices(n_max)
    # Q_nk obeys the recursion of Pbar_n^k in n (its coefficients do not involve s)
    # from the seed Q_kk = prod of the sectoral factors: evaluate it on Chebyshev
    # nodes of t in (-1, 1) and fit exactly (a polynomial of degree <= 12).
    t = np.cos(np.pi * (np.arange(64) + 0.5) / 64)
    q = assoc_legendre_unrolled(t, 1.0, n_max)  # s = 1: the seeds are the sectoral factors
    k = np.abs(m[rows])
    vals = np.stack([q[(int(nn), int(kk))] for nn, kk in zip(n[rows], k, strict=True)], axis=1)
    # Q_nk is even in t, of degree n - k <= n_max: n_max // 2 + 1 terms in t^2.
    basis = np.polynomial.legendre.legvander(2 * t * t - 1, n_max // 2)  # (64, n_max // 2 + 1)
    coef, *_ = np.linalg.lstsq(basis, vals, rcond=None)
    trig_col = np.where(m[rows] >= 0, 2 * k - (k > 0), 2 * k)
    return coef, trig_col


_TABLES: dict = {}


def factor_tables(n_max: int):
    """Cached :func:`_factor_tables`."""
    if n_max not in _TABLES:
        _TABLES[n_max] = _factor_tables(n_max)
    return _TABLES[n_max]


def basis_point(q, lq, x):
    """The three numbers the factorized basis takes at chart points q (F, 2), l = |q|,
    x = pi l / 2 L_M clipped to pi / 2: y = 2 t^2 - 1 and z = s e^{i lam} (its real
    and imaginary parts), with phi = pi/2 (1 - l/L_M), t = sin(phi) = cos(x),
    s = cos(phi) = sin(x) and lam = xi (eqs 32-34)."""
    t, s = jnp.cos(x), jnp.sin(x)
    lsafe = jnp.where(lq > 0, lq, 1.0)
    zr = s * jnp.where(lq > 0, q[:, 0] / lsafe, 1.0)
    zi = s * jnp.where(lq > 0, q[:, 1] / lsafe, 0.0)  # s e^{i lam}
    return 2 * t * t - 1, zr, zi


def basis_columns(y, zr, zi, n_even, n_max):
    """The factorized basis from :func:`basis_point`'s numbers: P_j(y) (N, n_even) and
    z^k = s^k (cos, sin)(k lam) as the columns [1, Re z, Im z, ..., Re z^n_max,
    Im z^n_max] (N, 2 n_max + 1)."""
    re, im = jnp.ones_like(zr), jnp.zeros_like(zr)
    cols = [re]
    for _ in range(n_max):
        re, im = re * zr - im * zi, re * zi + im * zr
        cols += [re, im]
    return shifted_legendre(y, n_even), jnp.stack(cols, axis=-1)


@partial(kernel, static_argnums=(7,))
def point_moments(w, u, y, zr, zi, coef, trig_col, n_max):
    """Reduce rule points to the four sums that give the coefficients.

    Per rule point (N,): the quadrature weight w, the height u and the basis' numbers
    (:func:`basis_point`). Returns (s_eu (r,), s_e (r,), s_wu (), s_w ()), the sums of
    w e u, w e, w u and w; the basis e = (P_j @ coef) z^k[:, trig_col] is contracted
    only at the end (one (N, 2 n_even) by (N, 2 n_max + 1) matrix product instead of
    r basis values a point). :func:`coefficients_from_sums` finishes.

    A kernel of its own, fed by the quadrature's point kernel, because XLA:CPU fuses
    each of the 2 n_max + 1 columns of z^k with everything upstream of it (the chart,
    its arctangent, the sines): inside one kernel the points' transcendentals were
    evaluated once per column, 2.5x the work of the whole quadrature
    (``benchmarks/results/surface/speed/session22/``).
    """
    n_even = coef.shape[0]
    pj, g = basis_columns(y, zr, zi, n_even, n_max)
    a = jnp.concatenate([pj * (w * u)[:, None], pj * w[:, None]], axis=1)  # (N, 2 n_even)
    mom = a.T @ g
    s_eu = jnp.sum(coef * mom[:n_even, trig_col], axis=0)
    s_e = jnp.sum(coef * mom[n_even:, trig_col], axis=0)
    return s_eu, s_e, w @ u, w.sum()


def coefficients_from_sums(parts) -> np.ndarray:
    """The coefficients of tau (u - u_bar), (s_eu - s_e s_wu / s_w) / 2 pi, from the
    chunks' :func:`point_moments` added in their fixed order (bit-reproducible)."""
    s_eu, s_e, s_wu, s_w = (sum(np.asarray(p[j]) for p in parts) for j in range(4))
    return (s_eu - s_e * (s_wu / s_w)) / (2 * np.pi)


@partial(kernel, static_argnums=(3,))
def face_points(xy, uc, radius, width):
    """The rule points of one chunk of faces, as :func:`point_moments` takes them
    ((7 F,) each, rule point by rule point)."""
    p0, p1, p2 = xy[:, 0], xy[:, 1], xy[:, 2]
    a_xy = _signed_area(p0, p1, p2)
    out = []
    for beta, weight in zip(RULE_POINTS, RULE_WEIGHTS, strict=True):
        q = beta[0] * p0 + beta[1] * p1 + beta[2] * p2
        lq, x, w = point_weight(q, a_xy, weight, radius, width)
        u = beta[0] * uc[:, 0] + beta[1] * uc[:, 1] + beta[2] * uc[:, 2]
        out.append((w, u, *basis_point(q, lq, jnp.minimum(x, 0.5 * np.pi))))
    return tuple(jnp.concatenate(t) for t in zip(*out, strict=True))


def face_sums(xy, uc, radius, coef, trig_col, n_max, width):
    """The face quadrature of one chunk of faces, reduced to the sums that give
    the coefficients directly (detection needs no B): two kernels, the rule points'
    numbers (:func:`face_points`) and their moments (:func:`point_moments`).

    The basis is factorized (see :func:`_factor_tables`), so that the sum over
    the chunk's quadrature points is one small matrix product,
    sum_q a_q P_j(2 t_q^2 - 1) g_c(q) (2 n_even by 2 n_max + 1), rather than r = 90
    basis values per point; the r coefficients are contracted from it at the end.

    Args:
        xy: (F, 3, 2) parameter-plane corners (padding faces: all zero).
        uc: (F, 3) u at the corners.
        radius: L_M. coef, trig_col: :func:`factor_tables` of n_max.
        n_max: N_H. width: the taper's share of L_M.

    Returns:
        (s_eu (r,), s_e (r,), s_wu (), s_w ()): sum_q w e(q) u(q), sum_q w e(q),
        sum_q w u(q) and sum_q w over the chunk's quadrature points q, with w as
        in :func:`corner_moments` and u linear in each face; the coefficients are
        (s_eu - s_e s_wu / s_w) / 2 pi summed over chunks, which is B @ u.
    """
    return point_moments(*face_points(xy, uc, radius, float(width)), coef, trig_col, n_max)


def patch_coefficients(
    chart, faces: np.ndarray, u_filled: np.ndarray, n_max: int, width: float
) -> np.ndarray:
    """The patch's analysed coefficients (r,), B @ u without forming B.

    ``u_filled`` is u on the filled analysis mesh (``lift @ u``). The same
    quadrature as :func:`patch_map` (a test holds the two together), reduced
    on the fly over chunks of ``COEF_CHUNK`` faces; the chunks' sums are added
    in a fixed order, so the result is reproducible bit for bit.
    """
    f = faces[chart.faces]
    n_f = len(f)
    n_pad = max(1, -(-n_f // COEF_CHUNK)) * COEF_CHUNK
    xy = np.zeros((n_pad, 3, 2))
    xy[:n_f] = chart.xy[f]
    uc = np.zeros((n_pad, 3))
    uc[:n_f] = u_filled[f]
    radius = float(chart.radius)
    coef, trig_col = (jax.device_put(t) for t in factor_tables(n_max))
    parts = [
        face_sums(jax.device_put(xy[i : i + COEF_CHUNK]), jax.device_put(uc[i : i + COEF_CHUNK]),
                  radius, coef, trig_col, n_max, float(width))
        for i in range(0, n_pad, COEF_CHUNK)
    ]  # fmt: skip
    return coefficients_from_sums(parts)


def patch_map(chart, faces: np.ndarray, lift: sp.csr_matrix, n_max: int, width: float) -> PatchMap:
    """Assemble the patch's B (see module docstring).

    ``faces`` index the filled analysis mesh; ``lift`` (n_filled, n_real) maps the
    real vertices' values to the filled mesh (fan centres are loop means), and
    B is returned over the real vertices. The quadrature runs in
    :func:`corner_moments` over fixed-size chunks of ``FACE_CHUNK`` faces (one
    compilation per N_H); it agrees with :func:`patch_map_reference` to rounding.
    """
    f = faces[chart.faces]
    n_f = len(f)
    n_pad = max(1, -(-n_f // FACE_CHUNK)) * FACE_CHUNK
    xy = np.zeros((n_pad, 3, 2))
    xy[:n_f] = chart.xy[f]
    radius = float(chart.radius)
    moms, wsums = [], []
    for i in range(0, n_pad, FACE_CHUNK):
        m, w = corner_moments(jax.device_put(xy[i : i + FACE_CHUNK]), radius, n_max, float(width))
        moms.append(m)
        wsums.append(w)
    mom = np.concatenate([np.asarray(m) for m in moms])[:n_f].reshape(3 * n_f, -1)
    wsum = np.concatenate([np.asarray(w) for w in wsums])[:n_f].ravel()
    # A corner counts (its vertex gets a column) when its face has a point inside L_M,
    # as in the reference, where such a point's interpolation reaches all three corners.
    live = np.repeat(np.asarray(wsum.reshape(n_f, 3).any(axis=1)), 3)
    corners = f.ravel()
    uniq, inv = np.unique(corners[live], return_inverse=True)
    gather = sp.csr_matrix(
        (np.ones(int(live.sum())), (inv, np.flatnonzero(live))), shape=(len(uniq), 3 * n_f)
    )
    b_local = gather @ mom  # (n_local, r): B's columns on the filled mesh
    w_local = gather @ wsum  # (n_local,)
    lift_local = lift[uniq].tocsc()  # (n_local, n_real)
    columns = np.flatnonzero(lift_local.getnnz(axis=0))
    lift_local = lift_local[:, columns]
    b = np.asarray(lift_local.T @ b_local).T / (2 * np.pi)  # (r, c)
    mean_row = np.asarray(lift_local.T @ w_local).ravel() / w_local.sum()
    b0 = mom.sum(axis=0) / (2 * np.pi)
    return PatchMap(columns=columns, matrix=b - np.outer(b0, mean_row))
