"""Forward and inverse surface-harmonic transforms of mirror-symmetric functions (eqs 13, 18-22).

The paper's transform of gridded samples, tested and benchmarked on its own; the scheme's
analysis does not call it (it integrates on the mesh's faces, :mod:`jaxmark.scheme.sampling`,
with the same basis of :mod:`jaxmark.spheroidal.legendre` and the normalization of eq. 22).

Normalization (used throughout the package; the constant ``alpha / 2 pi`` printed in eq. 22 does
not agree with eqs 14-17, which fix the one used here): with ``dOmega = cos(phi) dphi dlam``,

    u_nm = (1 / 4 pi) * int_sphere U(lam, phi) e_nm(lam, phi) dOmega,        (eq. 18)
    U(lam, phi) = sum_{n <= n_max} sum_{|m| <= n} u_nm e_nm(lam, phi).       (eq. 13)

For a mirror-symmetric ``U(lam, -phi) = U(lam, phi)`` (eq. 20) the parity of eq. 21 gives

    u_nm = (1 / 2 pi) * int_northern U e_nm dOmega   for n + m even,   u_nm = 0 for n + m odd.
                                                                             (eq. 22)

Coefficients use the flat layout ``n*n + n + m`` of :mod:`jaxmark.spheroidal.legendre`;
``values[j, k] = U(lam_k, phi_j)`` on a :class:`~jaxmark.spheroidal.grid.HemisphereGrid`.

On the grid the forward transform is a real DFT over ``lam`` restricted to the orders
``0..n_max`` (one matrix product with a cos/sin table, or ``rfft`` with
``make_plan(..., lam_transform="fft")``) followed by one Legendre contraction over the latitude
rings with the quadrature weights folded into the table; the inverse is the transposed
contraction followed by the inverse real DFT (a matrix product, or ``irfft``).  Everything is
float64, jitted and differentiable (forward and reverse mode).
"""

from __future__ import annotations

import dataclasses
import functools

import jax
import jax.numpy as jnp
import numpy as np

from jaxmark.kernel_cache import kernel

from .grid import HemisphereGrid, hemisphere_grid
from .legendre import (
    _assoc_legendre_ts,
    _degrees_orders,
    n_coefs,
    real_harmonics,
    symmetric_mask,
)

__all__ = [
    "TransformPlan",
    "basis_points",
    "forward_grid",
    "forward_grid_batch",
    "forward_points",
    "inverse_grid",
    "inverse_grid_batch",
    "make_plan",
    "synthesize_difference",
    "synthesize_points",
]

_INV_TWO_PI = 1.0 / (2.0 * np.pi)


_LAM_TRANSFORMS = ("dft", "fft")


@dataclasses.dataclass(frozen=True)
class TransformPlan:
    """Precomputed tables of the grid transforms (a JAX pytree; ``n_max`` is static aux data).

    Attributes:
        grid: the :class:`HemisphereGrid` (``n_phi`` rings, ``n_lambda`` longitudes).
        analysis: ``(n_max+1, n_phi, n_max//2+1)``; ``analysis[m, j, i]`` is
            ``weights_j / (2 n_lambda) * P*_{m+2i, m}(t_j)`` (0 where ``m + 2i > n_max``): the
            Legendre table of the symmetric (``n + m`` even) coefficients with the Gauss weights,
            the ``1/4pi`` and the ``2 pi / n_lambda`` of the trapezoid rule folded in.
        synthesis: ``(n_max+1, n_phi, n_max+1)``; ``synthesis[m, j, n] = P*_nm(t_j)`` (0 for
            ``m > n``).
        fourier: ``(n_lambda, n_max+1, 2)``; ``cos(m lam_k)`` and ``sin(m lam_k)``: the real
            DFT over ``lam`` restricted to the orders ``0..n_max`` that the transform needs.
        n_max: maximum degree (static).
        lam_transform: ``"dft"`` (default: the Fourier step over ``lam`` as one matrix product
            with ``fourier``; 2-3x faster than XLA's FFT on CPU at n_max = 12 on 64 x 128, see
            ``benchmarks/bench_transforms.py``) or ``"fft"`` (``jnp.fft.rfft`` / ``irfft``,
            O(n_lambda log n_lambda) per ring, for large grids); both give the same numbers to
            rounding (static).
    """

    grid: HemisphereGrid
    analysis: jax.Array
    synthesis: jax.Array
    fourier: jax.Array
    n_max: int
    lam_transform: str = "dft"

    @property
    def n_coefs(self) -> int:
        return (self.n_max + 1) ** 2


jax.tree_util.register_dataclass(
    TransformPlan,
    data_fields=["grid", "analysis", "synthesis", "fourier"],
    meta_fields=["n_max", "lam_transform"],
)


# jitted, so building a plan costs one compilation per (n_phi, n_max), not dozens of eager ops
_legendre_table = kernel(_assoc_legendre_ts, static_argnames="n_max")


def make_plan(
    n_max: int = 12, n_phi: int = 64, n_lambda: int = 128, *, lam_transform: str = "dft"
) -> TransformPlan:
    """Build the grid and the folded Legendre tables once.

    Args:
        n_max: maximum degree ``N_H`` of the analysis.
        n_phi: latitude rings of the northern hemisphere (Gauss-Legendre, see
            :func:`~jaxmark.spheroidal.grid.hemisphere_grid`).
        n_lambda: longitudes; must satisfy ``n_lambda >= 2 n_max + 1``.
        lam_transform: ``"dft"`` or ``"fft"``, how the Fourier step over ``lam`` is done (see
            :class:`TransformPlan`).

    The round trip ``forward_grid(inverse_grid(c)) == c`` is exact (to rounding) for
    symmetric coefficients when ``4 n_phi - 1 >= 2 n_max`` and ``n_lambda >= 2 n_max + 1``.
    """
    n_max = int(n_max)
    if n_max < 0:
        raise ValueError(f"n_max must be >= 0, got {n_max}")
    if n_lambda < 2 * n_max + 1:
        raise ValueError(f"n_lambda must be >= 2 n_max + 1 = {2 * n_max + 1}, got {n_lambda}")
    if lam_transform not in _LAM_TRANSFORMS:
        raise ValueError(f"lam_transform must be one of {_LAM_TRANSFORMS}, got {lam_transform!r}")
    grid = hemisphere_grid(n_phi, n_lambda)
    t = np.asarray(grid.t)
    s = np.sqrt((1.0 - t) * (1.0 + t))
    p = np.asarray(_legendre_table(t, s, n_max))  # (J, N, N)
    size = n_max + 1
    half = n_max // 2 + 1
    w = np.asarray(grid.weights) / (2.0 * n_lambda)
    analysis = np.zeros((size, grid.n_phi, half))
    for m in range(size):
        for i in range(half):
            n = m + 2 * i
            if n <= n_max:
                analysis[m, :, i] = w * p[:, n, m]
    synthesis = np.transpose(p, (2, 0, 1))  # (M, J, N)
    # m * k reduced mod n_lambda first: the angles are exact multiples of 2 pi / n_lambda.
    mk = np.outer(np.arange(n_lambda), np.arange(size)) % n_lambda
    angle = (2.0 * np.pi / n_lambda) * mk
    fourier = np.stack([np.cos(angle), np.sin(angle)], axis=-1)
    return TransformPlan(
        grid=grid,
        analysis=jnp.asarray(analysis),
        synthesis=jnp.asarray(synthesis),
        fourier=jnp.asarray(fourier),
        n_max=n_max,
        lam_transform=lam_transform,
    )


@functools.cache
def _forward_index(n_max: int) -> np.ndarray:
    """Flat coefficient <- position in the flattened (M, I, 2) analysis output (zero slot last)."""
    n, m = _degrees_orders(n_max)
    half = n_max // 2 + 1
    zero_slot = (n_max + 1) * half * 2
    am = np.abs(m)
    pos = (am * half + (n - am) // 2) * 2 + (m < 0)
    return np.where((n + m) % 2 == 0, pos, zero_slot)


@functools.cache
def _inverse_index(n_max: int) -> np.ndarray:
    """Position in (M, N, 2) synthesis input <- flat coefficient index (zero slot n_coefs)."""
    size = n_max + 1
    idx = np.full((size, size, 2), size * size, dtype=np.int64)
    for n in range(size):
        for m in range(n + 1):
            idx[m, n, 0] = n * n + n + m
            if m > 0:
                idx[m, n, 1] = n * n + n - m
    return idx


def _check_coeffs(coeffs: jax.Array, n_max: int) -> None:
    if coeffs.shape[-1:] != (n_coefs(n_max),):
        raise ValueError(
            f"coeffs must end in n_coefs({n_max}) = {n_coefs(n_max)}, got {coeffs.shape}"
        )


def _lam_analysis(plan: TransformPlan, values: jax.Array) -> jax.Array:
    """``sum_k U_bjk (cos, sin)(m lam_k)`` for m = 0..n_max: ``(B, J, K) -> (M, 2, B, J)``.

    The ``dft`` path is one matrix product ``(2M, K) x (B J, K)^T`` whose output is already
    order-major, as the Legendre step wants it (measured ~1.5x faster than ``(B J, K) x (K, 2M)``
    followed by a transpose at B = 1000 on 64 x 128).
    """
    size = plan.n_max + 1
    batch, n_phi, n_lambda = values.shape
    if plan.lam_transform == "fft":
        spec = jnp.fft.rfft(values, axis=-1)[..., :size]  # (B, J, M)
        x = jnp.stack([spec.real, -spec.imag], axis=0)  # (2, B, J, M)
        return jnp.transpose(x, (3, 0, 1, 2))
    fq = jnp.transpose(plan.fourier, (1, 2, 0)).reshape(2 * size, n_lambda)  # rows (m, c)
    x = jnp.einsum("qk,nk->qn", fq, values.reshape(batch * n_phi, n_lambda))
    return x.reshape(size, 2, batch, n_phi)


def _lam_synthesis(plan: TransformPlan, g: jax.Array) -> jax.Array:
    """``sum_m A_m cos(m lam_k) + B_m sin(m lam_k)``: ``(..., J, M, 2) -> (..., J, K)``."""
    size = plan.n_max + 1
    n_lambda = plan.grid.n_lambda
    if plan.lam_transform == "fft":
        scale = np.where(np.arange(size) == 0, 1.0, 0.5) * n_lambda
        spec = jax.lax.complex(g[..., 0] * scale, -g[..., 1] * scale)
        n_freq = n_lambda // 2 + 1
        spec = jnp.pad(spec, [(0, 0)] * (spec.ndim - 1) + [(0, n_freq - size)])
        return jnp.fft.irfft(spec, n=n_lambda, axis=-1)
    g = g.reshape(g.shape[:-2] + (2 * size,))
    return g @ plan.fourier.reshape(n_lambda, 2 * size).T


def _forward_batch(plan: TransformPlan, values: jax.Array) -> jax.Array:
    """``(B, n_phi, n_lambda) -> (B, n_coefs)``: Fourier step, then one batched Legendre matmul."""
    values = jnp.asarray(values, dtype=jnp.float64)
    grid_shape = (plan.grid.n_phi, plan.grid.n_lambda)
    if values.ndim != 3 or values.shape[-2:] != grid_shape:
        raise ValueError(f"values must be (B, *{grid_shape}), got {values.shape}")
    size = plan.n_max + 1
    batch, n_phi = values.shape[:2]
    x = _lam_analysis(plan, values).reshape(size, 2 * batch, n_phi)  # rows (c, b)
    c = jnp.matmul(x, plan.analysis)  # (M, 2B, I): weights folded into the table
    c = jnp.transpose(c.reshape(size, 2, batch, -1), (2, 0, 3, 1)).reshape(batch, -1)
    c = jnp.concatenate([c, jnp.zeros((batch, 1), c.dtype)], axis=-1)
    return c[:, _forward_index(plan.n_max)]


def _inverse_grid(plan: TransformPlan, coeffs: jax.Array) -> jax.Array:
    coeffs = jnp.asarray(coeffs, dtype=jnp.float64)
    _check_coeffs(coeffs, plan.n_max)
    padded = jnp.concatenate([coeffs, jnp.zeros(coeffs.shape[:-1] + (1,), coeffs.dtype)], axis=-1)
    cmn = padded[..., _inverse_index(plan.n_max)]  # (..., M, N, 2)
    g = jnp.einsum("...mnc,mjn->...jmc", cmn, plan.synthesis)  # (..., J, M, 2)
    return _lam_synthesis(plan, g)


@kernel
def forward_grid(plan: TransformPlan, values: jax.Array) -> jax.Array:
    """Forward transform (eq. 22) of one mirror-symmetric patch sampled on the plan's grid.

    Args:
        plan: from :func:`make_plan`.
        values: ``(n_phi, n_lambda)``, ``values[j, k] = U(lam_k, phi_j)`` on the northern half.

    Returns:
        ``(n_coefs,)`` coefficients ``u_nm`` in the flat layout; entries with ``n + m`` odd are
        exactly 0.
    """
    if jnp.ndim(values) != 2:
        raise ValueError(f"values must be (n_phi, n_lambda), got shape {jnp.shape(values)}")
    return _forward_batch(plan, jnp.asarray(values)[None])[0]


@kernel
def inverse_grid(plan: TransformPlan, coeffs: jax.Array) -> jax.Array:
    """Synthesis (eq. 13) of one patch on the plan's northern grid.

    Args:
        plan: from :func:`make_plan`.
        coeffs: ``(n_coefs,)`` in the flat layout.  All entries are used (the sum of eq. 13),
            including ``n + m`` odd ones, which are zero for any mirror-symmetric function.

    Returns:
        ``(n_phi, n_lambda)`` values ``sum_nm u_nm e_nm(lam_k, phi_j)``.
    """
    if jnp.ndim(coeffs) != 1:
        raise ValueError(f"coeffs must be (n_coefs,), got shape {jnp.shape(coeffs)}")
    return _inverse_grid(plan, coeffs)


@kernel
def forward_grid_batch(plan: TransformPlan, values: jax.Array) -> jax.Array:
    """:func:`forward_grid` over a leading patch axis: ``(B, n_phi, n_lambda) -> (B, n_coefs)``.

    Equal to ``jax.vmap(forward_grid, in_axes=(None, 0))``, computed as one Fourier step over
    the whole batch (a single matrix product, or a batched ``rfft``) and one batched Legendre
    matrix product per order.
    """
    if jnp.ndim(values) != 3:
        raise ValueError(f"values must be (B, n_phi, n_lambda), got shape {jnp.shape(values)}")
    return _forward_batch(plan, values)


@kernel
def inverse_grid_batch(plan: TransformPlan, coeffs: jax.Array) -> jax.Array:
    """:func:`inverse_grid` over a leading patch axis: ``(B, n_coefs) -> (B, n_phi, n_lambda)``."""
    if jnp.ndim(coeffs) != 2:
        raise ValueError(f"coeffs must be (B, n_coefs), got shape {jnp.shape(coeffs)}")
    return jax.vmap(_inverse_grid, in_axes=(None, 0))(plan, coeffs)


@functools.partial(kernel, static_argnames="n_max")
def basis_points(lam: jax.Array, phi: jax.Array, n_max: int) -> jax.Array:
    """Analysis basis of the symmetric transform at scattered points.

    Args:
        lam, phi: ``(n_points,)`` (any common shape is flattened) points of the northern half.
        n_max: maximum degree (static).

    Returns:
        ``(n_points, n_coefs)`` array ``e_nm(lam_p, phi_p) / (2 pi)`` for ``n + m`` even and 0
        for ``n + m`` odd, so that ``forward_points(...) == basis.T @ (weights * values)``
        exactly.  **Note the 1/(2 pi)**: for synthesis use :func:`synthesize_points`
        (``values = 2 pi * basis @ coeffs`` for symmetric coefficients).
    """
    lam = jnp.ravel(jnp.asarray(lam, dtype=jnp.float64))
    phi = jnp.ravel(jnp.asarray(phi, dtype=jnp.float64))
    e = real_harmonics(lam, phi, n_max)
    scale = np.where(symmetric_mask(n_max), _INV_TWO_PI, 0.0)
    return e * scale


@functools.partial(kernel, static_argnames="n_max")
def forward_points(
    lam: jax.Array, phi: jax.Array, weights: jax.Array, values: jax.Array, n_max: int
) -> jax.Array:
    """Forward transform (eq. 22) from scattered weighted samples of the northern half.

    Args:
        lam, phi: ``(n_points,)`` sample positions (``phi >= 0``; the symmetric basis is even in
            ``phi`` so a mirrored point gives the same result).
        weights: ``(n_points,)`` quadrature weights of ``dOmega = cos(phi) dphi dlam`` on the
            hemisphere (``sum(weights) ~ 2 pi`` for full coverage).
        values: ``(n_points,)`` samples of ``U``.
        n_max: maximum degree (static).

    Returns:
        ``(n_coefs,)``: ``(1/2pi) sum_p w_p U_p e_nm(lam_p, phi_p)`` for ``n + m`` even, exactly
        0 for ``n + m`` odd.
    """
    wv = jnp.ravel(jnp.asarray(weights, dtype=jnp.float64)) * jnp.ravel(
        jnp.asarray(values, dtype=jnp.float64)
    )
    return basis_points(lam, phi, n_max).T @ wv


@functools.partial(kernel, static_argnames="n_max")
def synthesize_points(coeffs: jax.Array, lam: jax.Array, phi: jax.Array, n_max: int) -> jax.Array:
    """Synthesis (eq. 13) at arbitrary points.

    Args:
        coeffs: ``(n_coefs,)`` flat layout (all entries used).
        lam, phi: broadcastable arrays of points, shape ``(...)``.
        n_max: maximum degree (static).

    Returns:
        ``(...)`` values ``sum_nm u_nm e_nm(lam, phi)``.
    """
    coeffs = jnp.asarray(coeffs, dtype=jnp.float64)
    if coeffs.ndim != 1:
        raise ValueError(f"coeffs must be (n_coefs,), got shape {coeffs.shape}")
    _check_coeffs(coeffs, n_max)
    return real_harmonics(lam, phi, n_max) @ coeffs


@functools.partial(kernel, static_argnames="n_max")
def synthesize_difference(
    new_coeffs: jax.Array,
    old_coeffs: jax.Array,
    lam: jax.Array,
    phi: jax.Array,
    n_max: int,
    mask: jax.Array | None = None,
) -> jax.Array:
    """Synthesis of coefficient changes only (eq. 51).

    ``sum_{(n,m) in mask} (new_nm - old_nm) e_nm(lam, phi)``; the caller adds the result to the
    original samples ``U`` rather than resynthesizing a truncated ``U``.

    Args:
        new_coeffs, old_coeffs: ``(n_coefs,)``.
        lam, phi: points, shape ``(...)``.
        n_max: maximum degree (static).
        mask: optional boolean ``(n_coefs,)``; only coefficients where it is True contribute
            (e.g. the set ``L_0`` of eq. 39, which excludes the DC term).  None: all.

    Returns:
        ``(...)`` values.
    """
    diff = jnp.asarray(new_coeffs, dtype=jnp.float64) - jnp.asarray(old_coeffs, dtype=jnp.float64)
    if mask is not None:
        diff = jnp.where(jnp.asarray(mask, dtype=bool), diff, 0.0)
    return synthesize_points(diff, lam, phi, n_max)
