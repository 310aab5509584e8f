"""A floor under the lattice's cells: asinh companding of the coefficients (issue 15).

The paper's lattice is relative: a coefficient u sits in a cell of width about 2c|u|.
The attacks' change of a coefficient is not: vertex noise moves every coefficient of
a patch by about the same absolute amount, s ||B_k|| (``benchmarks/results/surface/
coefficient-noise``), so the small coefficients, whose cells are narrower than that,
lose their votes, and most of the distortion goes to the large ones. At equal MRMS a
lattice whose cells never fall below a floor keeps those votes, on fine meshes
(``benchmarks/results/surface/lattice-floor``).

The floor is made by companding each coefficient before the paper's lattice sees it,

    h(u) = sign(u) r (|u| / u0 + sqrt(u^2 / u0^2 + 1)) = sign(u) r exp(asinh(|u| / u0)),

so that log|h| = log r + asinh(|u| / u0): for |u| >> u0 the lattice's relative cells
are relative cells of u (the paper's rule, unchanged), for |u| << u0 they are cells of
fixed width u0 L in u (L = log((1 + c) / (1 - c)), about 2c): a dithered uniform
quantizer, the additive noise's own shape. u0 (``Params.lattice_floor``) is in the
units of the coefficients, like t_min. |h| >= r for every u, and r = REF_FACTOR t_min
keeps |h (1 - c w)| >= t_min for c <= 1/2, so every analysed coefficient is in the
lattice; t_min no longer leaves the small ones out. Empty slots (u = 0 exactly: the
layout's unanalysed entries) stay 0, so they stay out of the lattice.

|h| is even in u, so a coefficient that an attack moves across zero keeps its vote.
The embedding moves h to the paper's target (eq. 49) and u to expand(target): a
target below r (a lattice point no u reaches) is replaced by the next one up.
``Params.lattice_floor = 0`` (the default) is the paper's lattice and changes nothing.

A ceiling over the cells (``Params.lattice_ceiling`` U1 > 0, issues 12 and 15) is the
other end: the distortion of an embedding goes mostly to a few patches whose relief
is large (on the 1k-vertex zoo blob one patch, its low-band rms 3.6e-2 against the
others' 2e-3 to 1e-2, took 2.14e-3 of a 2.16e-3 rms first step; on the igea two
patches of seven about 80% of its square). Above U1 the lattice's cells in u stop growing,

    log|h| = log|u|                   for |u| <= U1 (the paper's lattice, unchanged),
    log|h| = log U1 + (|u| - U1) / U1  above (cells of fixed width U1 L in u),

and D_L weighs a vote by min(|h|, U1), the cell's width in u over L, as the paper
weighs it by |u'| (the width of its relative cell): a coefficient above U1 is no
more reliable than one at U1, and D_L's weights are flatter (the zoo's wrong keys:
sd of D_L 0.040-0.054 against 0.049-0.074 without). The v model of H0 is the paper's
(a uniform position within its cell in log|h|), and the saddlepoint tail takes the
capped weights as they are. With a floor
too the ceiling applies to the floor's h, at H1 = h(U1): the floor's h is linear in
|u| far above u0, so the cells are again about fixed in u above U1, and the weights
(the floor's |h|) are capped at H1. Measured (``docs/design.md``, "A ceiling over the
lattice's cells"): U1 = 0.01 bounds the zoo's MRMS at 1.7e-4 at c = 0.01 (5.7e-4 without
it); at equal distortion it loses to the floor under attack on the bunny, the fandisk
and igea, so it is an option for meshes whose relief concentrates the distortion.
"""

from __future__ import annotations

import functools

import jax.numpy as jnp
import numpy as np

from jaxmark.kernel_cache import kernel
from jaxmark.scheme.bands import band_masks, n_max_from
from jaxmark.scheme.lattice import embed_coefficients, log_ratio

__all__ = [
    "REF_FACTOR",
    "compand",
    "compand_ceiling",
    "detector_coefficients",
    "embed_rule",
    "expand",
    "expand_ceiling",
    "weight_cap",
]

REF_FACTOR = 2.0
"""r / t_min: |h| >= r = 2 t_min, so |h (1 - c w)| >= t_min for every c <= 1/2."""


def _f64(x):
    return jnp.asarray(x, dtype=jnp.float64)


@kernel
def compand(u, floor, ref):
    """h(u) (module docstring) for floor u0 > 0 and reference r > 0; exact zeros
    stay zero. Any shapes that broadcast; float64."""
    u = _f64(u)
    a = jnp.abs(u) / _f64(floor)
    h = _f64(ref) * (a + jnp.sqrt(a * a + 1.0))
    return jnp.where(u == 0.0, 0.0, jnp.where(u < 0.0, -h, h))


@kernel
def expand(h, floor, ref):
    """The inverse of :func:`compand` on |h| >= r: sign(h) u0 sinh(log(|h| / r));
    zeros stay zero. Below the floor h carries u to about 1e-16 u0 absolute (h is
    near r there), far inside a cell of u0 L."""
    h = _f64(h)
    a = jnp.abs(h) / _f64(ref)
    safe = jnp.where(a > 0.0, a, 1.0)
    # sinh(log a) = (a - 1)(a + 1) / 2a; a - 1 is exact near a = 1 (Sterbenz), so
    # the only error is h's own: u0 times the rounding of |h| / r, about 1e-16 u0.
    u = _f64(floor) * (safe - 1.0) * (safe + 1.0) / (2.0 * safe)
    return jnp.where(h == 0.0, 0.0, jnp.where(h < 0.0, -u, u))


LOG_H_MAX = 700.0
"""|u| / U1 - 1 is clipped here, so that h stays finite (exp(700) ~ 1e304)."""


@kernel
def compand_ceiling(u, ceiling):
    """h(u) of the ceiling (module docstring): u itself where |u| <= U1, sign(u) U1
    exp(|u| / U1 - 1) above; exact zeros stay zero. Any shapes; float64."""
    u = _f64(u)
    c = _f64(ceiling)
    a = jnp.abs(u)
    h = jnp.where(a <= c, a, c * jnp.exp(jnp.minimum(a / c - 1.0, LOG_H_MAX)))
    return jnp.where(u < 0.0, -h, h)


@kernel
def expand_ceiling(h, ceiling):
    """The inverse of :func:`compand_ceiling`: h where |h| <= U1, sign(h) U1 (1 +
    log(|h| / U1)) above."""
    h = _f64(h)
    c = _f64(ceiling)
    a = jnp.abs(h)
    u = jnp.where(a <= c, a, c * (1.0 + jnp.log(jnp.where(a > c, a, c) / c)))
    return jnp.where(h < 0.0, -u, u)


def weight_cap(params) -> float:
    """The largest weight a vote of D_L takes, in the lattice's h: U1
    (``params.lattice_ceiling``), or h(U1) of the floor's compander where there is a
    floor too; inf without a ceiling (the paper's weights |u'|, or the floor's |h|)."""
    if not params.lattice_ceiling > 0:
        return float("inf")
    if params.lattice_floor > 0:
        ref = REF_FACTOR * params.t_min
        return float(compand(params.lattice_ceiling, params.lattice_floor, ref))
    return float(params.lattice_ceiling)


def _low_band(n_coef: int, params) -> np.ndarray:
    """(n_coef,) mask of the low band L_L: the floor applies to D_L's coefficients."""
    return band_masks(n_max_from(n_coef), params.n_low, params.n_high)[0]


def detector_coefficients(coeffs, params):
    """The coefficients the lattice and the detector see: those of the low band
    companded when ``params.lattice_floor > 0`` or ``params.lattice_ceiling > 0``, the
    rest (and everything without either, the paper's lattice) as they are. Works on
    numpy and JAX arrays, inside jit too (``params`` is static). The high band keeps
    the paper's lattice: its coefficients are small and many, so a floor there would
    spend the distortion on D_H, which decides nothing."""
    floor, ceiling = params.lattice_floor > 0, params.lattice_ceiling > 0
    if not (floor or ceiling):
        return coeffs
    low = _low_band(jnp.shape(coeffs)[-1], params)
    h = compand(coeffs, params.lattice_floor, REF_FACTOR * params.t_min) if floor else coeffs
    if ceiling:
        h = compand_ceiling(h, weight_cap(params))
    return jnp.where(low, h, _f64(coeffs))


@functools.partial(kernel, static_argnames=("floored", "capped"))
def _embed_companded(u, w, c, t_min, floor, low, cap, floored, capped):
    """The low band's targets through the compander: the floor's h (``floored``), then
    the ceiling at ``cap`` (``capped``: U1 alone, or h(U1) in the floor's h); the paper's
    eq. 49 on the lattice of h, and back to u. The other bands keep eq. 49 on u."""
    ref = REF_FACTOR * _f64(t_min)
    h = compand(u, floor, ref) if floored else _f64(u)
    if capped:
        h = compand_ceiling(h, cap)
    t, moved = embed_coefficients(h, w, c, t_min)
    c = _f64(c)
    if floored:
        # A lattice point below r is reached by no u: take the next one up (one cell).
        t = jnp.where(moved & (jnp.abs(t) < ref), t * (1.0 + c) / (1.0 - c), t)
    if capped:
        t = expand_ceiling(t, cap)
    if floored:
        t = expand(t, floor, ref)
    t = jnp.where(moved, t, u)
    t_paper, moved_paper = embed_coefficients(u, w, c, t_min)
    return jnp.where(low, t, t_paper), jnp.where(low, moved, moved_paper)


def _lattice_rule(u, w, c, params):
    floored, capped = params.lattice_floor > 0, params.lattice_ceiling > 0
    if not (floored or capped):
        return embed_coefficients(u, w, c, params.t_min)
    low = _low_band(np.shape(u)[-1], params)
    cap = weight_cap(params) if capped else 1.0
    return _embed_companded(
        u, w, c, params.t_min, params.lattice_floor, low, cap, floored=floored, capped=capped
    )


@functools.partial(kernel, static_argnames=("floor",))
def _compensate(u, t, moved, c, alpha, floor, ref):
    """u moved ``alpha`` of the way to its target t in the lattice's scale: log|h| of
    the companded low band (log|u| elsewhere, the paper's relative lattice). Only
    where t is u's nearest lattice point (within half a cell, L / 2): a target that
    the floor moved one cell up (the nearest point lay below r, where no u reaches)
    is reached in full, since a fraction of that move would leave the coefficient
    nearer the unreachable point."""
    if floor > 0:
        hu, ht = compand(u, floor, ref), compand(t, floor, ref)
    else:
        hu, ht = _f64(u), _f64(t)
    lu = jnp.log(jnp.where(moved, jnp.abs(hu), 1.0))
    lt = jnp.log(jnp.where(moved, jnp.abs(ht), 1.0))
    half = 0.5 * log_ratio(c)
    nearest = jnp.abs(lt - lu) <= half * (1.0 + 1e-9)
    h = jnp.sign(ht) * jnp.exp(jnp.where(nearest, lu + alpha * (lt - lu), lt))
    if floor > 0:
        h = expand(h, floor, ref)  # the high band's entries are discarded by the caller
    return jnp.where(moved & nearest, h, t)


def embed_rule(u, w, c, params):
    """The embedding rule for coefficients u (..., n_coef) with watermark w and
    strengths c (broadcastable): (wu, moved) as
    :func:`jaxmark.scheme.lattice.embed_coefficients` gives them, on companded
    low-band coefficients where ``params.lattice_floor > 0`` (wu back in the units
    of u), the paper's eq. 49 elsewhere. With ``params.compensation`` alpha < 1 the
    low band's targets lie alpha of the way from u to those lattice points, in the
    lattice's logarithmic scale (the scalar Costa scheme; in full where the floor
    took the next point up, :func:`_compensate`); the high band's are the lattice
    points."""
    t, moved = _lattice_rule(u, w, c, params)
    if params.compensation == 1.0:
        return t, moved
    low = _low_band(np.shape(u)[-1], params)
    floor, ref = float(params.lattice_floor), REF_FACTOR * params.t_min
    dc = _compensate(u, t, moved, c, params.compensation, floor, ref)
    return jnp.where(low, dc, t), moved
