"""A detector that weighs each coefficient by its reliability (issue 15, first candidate).

With the charts held, the coefficients of a patch are linear in the vertices'
spheroidal heights, c = B u (:class:`jaxmark.scheme.sampling.PatchMap`). Independent
noise of size s in each u_i then moves coefficient k by a Gaussian-like amount of
spread sigma_k = s ||B_k||_2 (the row norm; the attacks move every vertex
independently, whatever metric the embedder's step uses, so the plain row norm is
the right one and not the vertex-area-weighted one). The detector knows B from the
suspect's own analysis, so sigma_k / s is blind.

**The vote of one coefficient.** On a marked coefficient x = |u'(1 - c w)| sits on
a lattice point q; noise makes it x = q (1 + delta) with delta = Delta / |u'|. The
normalised residual v of eq. 60 is, in the cell of lattice point q_j = q e^{jL}
(edges q_j / (1 + c), q_j / (1 - c)), v = 1 - |t / q_j - 1| (1 - c) / c with
t = x / q: a saw-tooth of period about 2c in delta. For delta ~ N(0, (rho c)^2),
rho = sigma_k / (c |u'_k|) the noise in units of the lattice's relative half-cell,
E[v] is a sum over cells of two linear pieces against the normal density, in
closed form (:func:`vote_gain`). Its excess over the H0 mean, g(rho) = E1[v] -
E0[v], falls from 1 - E0[v] ~ 0.495 at rho = 0 like exp(-pi^2 rho^2 / 2) (the
saw-tooth's fundamental).

**The statistic.** D_W = sum_S omega_k v_k / sum_S omega_k over the band's S_F.
D_L is the same statistic with omega = |u'|. The weights do not depend on the
watermark under test, so under H0 the v are those of D_L's model (x uniform in its
cell) and the false-alarm probability of D_W is the saddlepoint tail of
:mod:`jaxmark.scheme.tail` with the weights omega, stated exactly as D_L's is. Two
weightings (:func:`reliability_weights`):

* ``"tilt"`` (the detector's): omega_k = lambda_k with K0'(lambda_k) = E1[v_k]
  (:func:`vote_tilt`), K0 the H0 cumulant generating function of v. This maximises
  the Chernoff exponent of the H0 tail at the statistic's H1 mean, which is what a
  Pfa of 1e-9 and below is about. For a reliable vote lambda ~ 1 / E1[1 - v] ~
  1 / rho ~ |u'| / (s ||B_k||): D_L's weight corrected by the row norm, and only a
  global scale for small rho, so a wrong s matters little there; for an unreliable
  one it tends to the deflection weight below.
* ``"deflection"``: omega_k = g(rho_k) / Var0(v_k), the linear weight that maximises
  (E1 D - E0 D) / sd0(D) (the Gaussian criterion). It saturates for reliable
  votes, and so loses the far tail that a few certain votes give (measured on the
  torus of :mod:`jaxmark.mesh.zoo`: log10 Pfa -39.7 against D_L's -55.1 after
  Taubin 2, where the tilt gives -56.6).

A likelihood-ratio statistic sum log f1(v) / f0(v) would be optimal for a known s
but is not linear in v, and its tail would need a new cumulant generating function
per coefficient; the linear form keeps the existing, tested tail.

**s.** Unknown to the detector. It is estimated blindly from the suspect
(:func:`noise_scale`): the robust spread of the bi-Laplacian residual L^2 u over
the analysed component, scaled by its factor for i.i.d. noise. The mesh's own
vertex-scale detail enters the estimate as noise; on an unattacked marked mesh
every v is 1 whatever the weights, so an overestimate costs nothing there.
``Params.reliability_noise`` fixes s instead.

:func:`vote_gain_reference` is the plain numpy version of the kernel (a fine
trapezoid rule over delta, the residual from :mod:`jaxmark.scheme.lattice`), which
:func:`vote_gain` is tested against.
"""

from __future__ import annotations

import functools
import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import scipy.sparse as sp
from jax.scipy.special import ndtr

from jaxmark.kernel_cache import kernel
from jaxmark.scheme import lattice as _lattice
from jaxmark.scheme.bands import band_masks
from jaxmark.scheme.detection_ratio import band_ratio, quantization_residuals
from jaxmark.scheme.keys import full_layout
from jaxmark.scheme.normal import LN10
from jaxmark.scheme.tail import (
    _cgf_terms,
    _v_constants,
    h0_v_moments,
    log_tail_saddlepoint,
    threshold_for_pfa_saddlepoint,
)

__all__ = [
    "RHO_MAX",
    "WeightedStats",
    "noise_scale",
    "reliability_weights",
    "row_norms",
    "vote_gain",
    "vote_tilt",
    "vote_tilt_reference",
    "WEIGHTINGS",
    "vote_gain_reference",
    "weighted_detection",
    "weighted_ratio",
]

#: rho beyond which a vote carries nothing (g(4) / g(0) ~ 1e-35): weight 0.
RHO_MAX = 4.0
_CELLS = 24  # cells each side of the lattice point summed (8 sigma at rho = 4, c <= 0.5)
_SQRT_2PI = math.sqrt(2.0 * math.pi)


def _f64(x):
    return jnp.asarray(x, dtype=jnp.float64)


def _vote_miss(rho, c):
    """E[1 - v] of a marked coefficient at noise rho (see :func:`vote_gain`), summed
    from the pieces of 1 - v directly, so that it keeps its relative precision as
    rho -> 0 (it falls like rho c beta sqrt(2 / pi))."""
    r = jnp.clip(rho, 1e-300, RHO_MAX)
    sig = (r * c)[..., None]
    cc = c[..., None]
    k = jnp.arange(-_CELLS, _CELLS + 1, dtype=jnp.float64)
    q = jnp.exp(k * _lattice.log_ratio(cc))
    beta = (1.0 - cc) / (cc * q)
    lo, mid, hi = q / (1.0 + cc) - 1.0, q - 1.0, q / (1.0 - cc) - 1.0

    def piece(alpha, slope, a, b):
        za, zb = a / sig, b / sig
        pa, pb = jnp.exp(-0.5 * za * za) / _SQRT_2PI, jnp.exp(-0.5 * zb * zb) / _SQRT_2PI
        return alpha * (ndtr(zb) - ndtr(za)) + slope * sig * (pa - pb)

    # 1 - v = (mid - delta) beta below the lattice point, (delta - mid) beta above it
    ev = piece(mid * beta, -beta, lo, mid) + piece(-mid * beta, beta, mid, hi)
    return jnp.sum(ev, axis=-1)


@kernel
def vote_gain(rho, c):
    """g(rho) = E[v | delta ~ N(0, (rho c)^2)] - E0[v] for a marked coefficient.

    v is the normalised residual of eq. 60 of x = q (1 + delta), q a lattice point
    (see the module docstring), E0[v] its H0 mean (:func:`h0_v_moments`). Closed
    form: in cell j (lattice point q_j = e^{jL} in units of q) 1 - v is linear on
    [q_j / (1 + c), q_j] and on [q_j, q_j / (1 - c)], and
    int_a^b (alpha + beta d) phi_sigma(d) dd = alpha [Phi(b/sigma) - Phi(a/sigma)]
    + beta sigma [phi(a/sigma) - phi(b/sigma)]; 2 x 49 cells are summed. Shapes of
    ``rho`` and ``c`` broadcast; rho >= RHO_MAX gives 0, rho = 0 gives 1 - E0[v].
    """
    rho, c = jnp.broadcast_arrays(_f64(rho), _f64(c))
    m0 = h0_v_moments(c)[0]
    g = (1.0 - m0) - _vote_miss(rho, c)
    g = jnp.where(rho <= 0.0, 1.0 - m0, g)
    return jnp.where(rho >= RHO_MAX, 0.0, jnp.maximum(g, 0.0))


_TILT_MAX = 1e8  # the largest tilt weight (rho -> 0); ~1 / E1[1 - v]
_TILT_STEPS = 90


@kernel
def vote_tilt(rho, c):
    """lambda with K0'(lambda) = E1[v]: the exponential tilt of the H0 law of v that
    moves its mean to the marked coefficient's mean at noise rho.

    For the linear statistic sum_i omega_i v_i, the Chernoff exponent of its H0 tail
    at its H1 mean, sup_t [t sum omega_i E1 v_i - sum K0(t omega_i)], is largest for
    omega_i proportional to this lambda_i (the maximiser of each term). Near the H0
    mean it is the deflection weight g / Var0; for a reliable vote (E1[1 - v] -> 0)
    it grows like 1 / E1[1 - v] ~ 1 / rho, where g / Var0 saturates. 0 where
    E1[v] <= E0[v] (rho >= RHO_MAX included); capped at 1e8 (rho = 0). Bisection on
    ln lambda (90 steps) with 1 - K0'(lambda) from :mod:`jaxmark.scheme.tail`'s
    cumulant generating function, so that it keeps its precision near 1.
    """
    rho, c = jnp.broadcast_arrays(_f64(rho), _f64(c))
    m0 = h0_v_moments(c)[0]
    miss = jnp.where(rho <= 0.0, 0.0, _vote_miss(rho, c))
    target = jnp.log(jnp.maximum(miss, 1e-300))
    av, bv, l1a, m, coef = _v_constants(c)

    def one_minus_kp(lam):
        ref, _, dk, _ = _cgf_terms(lam, av, bv, l1a, m, coef)
        return (1.0 - ref) - dk

    def body(_, carry):
        lo, hi = carry
        mid = 0.5 * (lo + hi)
        above = jnp.log(one_minus_kp(jnp.exp(mid))) > target  # K0' too small: raise
        return jnp.where(above, mid, lo), jnp.where(above, hi, mid)

    lo = jnp.full(rho.shape, math.log(1e-12))
    hi = jnp.full(rho.shape, math.log(_TILT_MAX))
    lo, hi = jax.lax.fori_loop(0, _TILT_STEPS, body, (lo, hi))
    lam = jnp.where(rho <= 0.0, _TILT_MAX, jnp.exp(0.5 * (lo + hi)))
    ok = (1.0 - miss > m0) & (rho < RHO_MAX)
    return jnp.where(ok, lam, 0.0)


def vote_gain_reference(rho: float, c: float, n: int = 200001) -> float:
    """:func:`vote_gain` the plain way, for tests: v of eq. 60 at x = 1 + delta, with
    the cell from :func:`jaxmark.scheme.lattice.quantize` on a lattice that has 1 as
    its point q^50 (t_min = e^{-50 L} / (1 - c)), integrated against the normal
    density by the trapezoid rule on ``n`` points over +-10 sigma."""
    rho, c = float(rho), float(c)
    m0 = float(h0_v_moments(c)[0])
    if rho <= 0:
        return 1.0 - m0
    if rho >= RHO_MAX:
        return 0.0
    sig = rho * c
    d = np.linspace(-10 * sig, 10 * sig, n)
    # a lattice with a point exactly at 1: t_min = d^0 with q^j = 1 for j = 50
    lr = float(np.log1p(c) - np.log1p(-c))
    t_min = math.exp(-50 * lr) / (1.0 - c)
    x = 1.0 + d
    qx = np.asarray(_lattice.quantize(x, c, t_min))
    v = 1.0 - np.abs((x - qx) * (1.0 - c)) / np.abs(qx * c)
    phi = np.exp(-0.5 * (d / sig) ** 2) / (sig * _SQRT_2PI)
    return float(np.trapezoid(v * phi, d)) - m0


def vote_tilt_reference(rho: float, c: float) -> float:
    """:func:`vote_tilt` the plain way, for tests: the tilted mean of the H0 density of
    v (1/(1+a) on (0, 1-a], 2/(1+a) on (1-a, 1], a = (1-c)/(1+c)) by the midpoint
    rule on 400000 points, set equal to E1[v] from :func:`vote_gain_reference`, solved
    by brentq in ln lambda."""
    from scipy.optimize import brentq

    m0 = float(h0_v_moments(c)[0])
    e1 = m0 + vote_gain_reference(rho, c)
    if not e1 > m0:
        return 0.0
    a = (1.0 - c) / (1.0 + c)
    n = 400000
    v = (np.arange(n) + 0.5) / n
    dens = np.where(v <= 1.0 - a, 1.0, 2.0) / (1.0 + a)

    def tilted_mean(lam):
        e = np.exp(lam * (v - 1.0)) * dens
        return float(np.sum(v * e) / np.sum(e))

    return float(math.exp(brentq(lambda y: tilted_mean(math.exp(y)) - e1, -20.0, 12.0, xtol=1e-13)))


def row_norms(maps, rows, n_coef: int) -> np.ndarray:
    """||B_k||_2 of every coefficient, (K, n_coef) (zero outside ``rows``), from the
    analysis' per-patch :class:`~jaxmark.scheme.sampling.PatchMap` list."""
    norms = [np.sqrt(np.einsum("ij,ij->i", m.matrix, m.matrix)) for m in maps]
    return full_layout(np.reshape(norms, (len(maps), len(rows))), rows, n_coef)


def noise_scale(u, faces) -> float:
    """A blind estimate of the per-vertex noise s in u, from the suspect alone.

    With L = I - D^-1 A the umbrella operator of the analysed component, the
    bi-Laplacian residual r = L^2 u of i.i.d. noise of spread s has spread
    s ||(L^2)_i||_2 at vertex i, while that of a smooth u is of fourth order in
    the edge length (the plain umbrella residual L u keeps the curvature term,
    which on a 10k-vertex torus equals 0.15% noise). Returns
    median_i |r_i| / ||(L^2)_i|| / 0.6745 (the MAD scale of a normal variable).
    ``u`` (n,), ``faces`` (m, 3) of the analysed component."""
    u = np.asarray(u, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    n = len(u)
    e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    e = np.unique(np.sort(e, axis=1), axis=0)
    ij = (np.concatenate([e[:, 0], e[:, 1]]), np.concatenate([e[:, 1], e[:, 0]]))
    adj = sp.csr_matrix((np.ones(2 * len(e)), ij), shape=(n, n))
    deg = np.asarray(adj.sum(axis=1)).ravel()
    ok = deg > 0
    lap = sp.eye(n, format="csr") - sp.diags(np.where(ok, 1.0 / np.where(ok, deg, 1.0), 0.0)) @ adj
    l2 = (lap @ lap).tocsr()
    gain = np.sqrt(np.asarray(l2.multiply(l2).sum(axis=1)).ravel())
    r = np.abs(l2 @ u)[ok] / gain[ok]
    return float(np.median(r) / 0.6744897501960817)


WEIGHTINGS = ("tilt", "deflection")


@functools.partial(kernel, static_argnames=("weighting",))
def reliability_weights(coeffs, norms, s, c, weighting="tilt"):
    """The weights of D_W at rho = s ||B_k|| / (c |u'_k|) (0 where |u'| = 0):
    ``"tilt"`` (default) :func:`vote_tilt`, the Chernoff-optimal weight for the
    far tail; ``"deflection"`` g(rho) / Var0(v), the weight that maximises
    (E1 D - E0 D) / sd0 D. ``coeffs``, ``norms`` (K, n_coef); ``s`` scalar;
    ``c`` broadcastable."""
    a = jnp.abs(_f64(coeffs))
    c = jnp.broadcast_to(_f64(c), a.shape)
    rho = _f64(s) * _f64(norms) / jnp.where(a > 0, c * a, 1.0)
    rho = jnp.where(a > 0, rho, RHO_MAX)
    if weighting == "tilt":
        return vote_tilt(rho, c)
    if weighting == "deflection":
        return vote_gain(rho, c) / h0_v_moments(c)[1]
    raise ValueError(f"weighting must be one of {WEIGHTINGS}, got {weighting!r}")


class WeightedStats(NamedTuple):
    """D_W of one band and its H0 tail (float64 / int64 scalars)."""

    d: jax.Array
    log10_pfa: jax.Array
    count: jax.Array  # entries of S_F with omega > 0
    sigma: jax.Array  # the paper-style sqrt(sum omega^2 / 12) / sum omega
    n_eff: jax.Array  # (sum omega)^2 / sum omega^2, the effective number of votes


@functools.partial(kernel, static_argnames=("n_low", "n_high", "band"))
def _weighted(coeffs, w, c, t_min, omega, *, n_low, n_high, band):
    n_max = int(round(math.sqrt(coeffs.shape[-1]))) - 1
    low, high = band_masks(n_max, n_low, n_high)
    cols = {"low": low, "high": high, "both": low | high}[band]
    _, _, v, in_lattice = quantization_residuals(coeffs, w, c, t_min)
    omega = jnp.broadcast_to(_f64(omega), coeffs.shape)
    sel = in_lattice & jnp.asarray(cols)[None, :] & (omega > 0)
    ratio = jnp.where(sel, 1.0 - v, 0.0)
    count, d, sigma = band_ratio(omega, ratio, sel)
    ok = count > 0
    cb = jnp.broadcast_to(_f64(c), coeffs.shape)
    lp = log_tail_saddlepoint(jnp.where(ok, d, 1.0), omega, sel, cb)
    lp = jnp.where(ok, lp, 0.0)
    om = jnp.where(sel, omega, 0.0)
    n_eff = jnp.where(ok, jnp.sum(om) ** 2 / jnp.where(ok, jnp.sum(om * om), 1.0), 0.0)
    return WeightedStats(d, lp / LN10, count, sigma, n_eff), sel


def weighted_ratio(coeffs, w, c, t_min, omega, n_low, n_high, band="low"):
    """D_W over a band (``"low"``: degrees 1..N_L as D_L, ``"high"``, ``"both"``) with
    its saddlepoint log10 Pfa; returns (:class:`WeightedStats`, the S_F mask used)."""
    return _weighted(
        _f64(coeffs), w, c, t_min, omega, n_low=int(n_low), n_high=int(n_high), band=band
    )


def weighted_detection(analyzer, analysis, streams, params):
    """The :class:`~jaxmark.scheme.watermark.Detection` of ``Params(detector="weighted")``:
    d_low, pfa_low, log10_pfa_low, threshold_low, sigma_low, n_low and the verdict are
    those of D_W over the low band (:func:`weighted_ratio`); d_high and its Pfa are
    D_H's as before. ``analysis`` must carry its maps."""
    from jaxmark.scheme.embedder import ratios, strengths, watermarks
    from jaxmark.scheme.watermark import Detection

    a = analyzer.with_maps(analysis)
    coeffs = np.asarray(a.coeffs)
    w = watermarks(streams, params)[np.asarray(a.patch_ids)]
    c = strengths(params)
    s = params.reliability_noise
    if s is None:
        s = noise_scale(a.jacobi[2], analyzer.faces)
    norms = row_norms(a.maps, analyzer.rows, coeffs.shape[1])
    omega = reliability_weights(coeffs, norms, s, c[None, :])
    cc = c[None, :]
    st, sel = weighted_ratio(coeffs, w, cc, params.t_min, omega, params.n_low, params.n_high)
    base = ratios(coeffs, w, params)
    thr = (
        float(threshold_for_pfa_saddlepoint(params.pfa, omega, sel, c[None, :]))
        if bool(np.any(sel))
        else math.nan
    )
    d = float(st.d)
    lp = float(st.log10_pfa)
    return Detection(
        d_low=d,
        d_high=float(base.d_high),
        pfa_low=10.0**lp,
        pfa_high=float(base.pfa_high),
        log10_pfa_low=lp,
        log10_pfa_high=float(base.log10_pfa_high),
        threshold_low=thr,
        sigma_low=float(st.sigma),
        sigma_high=float(base.sigma_high),
        watermarked=bool(not math.isnan(d) and lp <= math.log10(params.pfa)),
        n_low=int(st.count),
        n_high=int(base.n_high_used),
        n_patches=len(a.patch_ids),
    )
