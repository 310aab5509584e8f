"""Cho, Prost and Jung's blind watermarking by the distribution of vertex norms.

J.-W. Cho, R. Prost, H.-Y. Jung, "An oblivious watermarking for 3-D polygonal meshes
using distribution of vertex norms", IEEE Trans. Signal Processing 55(1), 2007: the
standard blind robust baseline that Konstantinides et al. (TMM 2009) compare with in
their Table III (this module: embedding, extraction, detection; the parameters and
keys are in :mod:`~jaxmark.baselines.cho_params`, the histogram in
:mod:`~jaxmark.baselines.cho_histogram`). One bit per bin of the vertex-norm histogram:

1. Centre. The mesh's centre of gravity ``c``; every vertex ``v_i`` in spherical
   coordinates about it, ``rho_i = |v_i - c|`` and the direction ``(v_i - c) / rho_i``.
   Public ports (for example a MATLAB one measuring ``sqrt(x^2 + y^2 + z^2)``) take the
   norms from the origin; that is not the paper's method and is not translation
   invariant. The paper names the centre of gravity of the model without a formula.
   Here ``c`` is, by default, the AREA-WEIGHTED SURFACE CENTROID (``ChoParams.centre =
   "surface"``: face barycentres weighted by area, the centre of mass of a uniform
   shell, the definition Konstantinides et al. insist on in their Section IV-A and the
   one ``jaxmark.attacks`` uses). ``centre = "vertex"`` is the plain mean of the
   referenced vertices, the reading of most ports and of later work (Rolland-Neviere,
   Doerr, Alliez, IEEE TIFS 2014, who replace it by integral centroids "in particular
   for simplification attacks"). Why the surface centroid: the vertex mean follows the
   sampling density, and quadric simplification, which removes vertices where the
   surface is flat, moves it by 1.5-3 bin widths at 64 bins (bunny and bumpy blob,
   30-70% of the vertices removed), so that every bit is lost (BER 0.44-0.53); the
   surface centroid moves by under 0.04 bin widths there (BER 0.05-0.3). The baseline
   should not lose for a reason its authors did not intend, and a stronger baseline
   only makes the comparison with jaxmark harder. Unreferenced vertices (the bunny file
   has 1,113) are not part of the surface: they play no part and are never moved.
2. Bins. ``N = n_bits`` bins of equal width ``(rho_max - rho_min) / N`` between the
   smallest and largest norm; bin ``n`` holds ``rho_min + n w <= rho < rho_min +
   (n + 1) w``. The two vertices at ``rho_min`` and ``rho_max`` belong to no bin and are
   never moved, so the bin edges survive embedding (paper: strict inequalities).
3. Normalisation. In bin ``n`` the norms map affinely onto the unit interval: Method I
   ``x = (rho - lo_n) / w`` in [0, 1] (a uniform distribution has mean 1/2); Method II
   ``y = 2 x - 1`` in [-1, 1] (a uniform distribution has mean 0 and second moment
   ``E[y^2] = 1/3``).
4. Histogram mapping. Method I ``x -> x^k``; Method II ``y -> sign(y) |y|^k``, with
   ``k > 0`` per bin. Bit 1 asks for the bin mean (I) or second moment (II) to reach
   ``1/2 + alpha`` or ``1/3 + alpha``; bit 0 for ``1/2 - alpha`` or ``1/3 - alpha``.
   The paper's iteration: ``k = 1``, then ``k -= delta_k`` (bit 1) or ``k += delta_k``
   (bit 0) until the statistic of the mapped values meets its target, at most
   ``max_iter`` steps (and ``k`` stays > 0). Both statistics decrease monotonically in
   ``k``, so the first step that meets the target is found by bisection over the step
   count: the same ``k`` as stepping one ``delta_k`` at a time, in ~log2(max_iter)
   evaluations instead of up to ``max_iter``.
5. Back to Cartesian. ``rho' = lo_n + w x'`` (``x' = (y' + 1) / 2`` for II), ``v' = c +
   rho' (v - c) / rho``: the direction is kept, only the norm changes.

Extraction is blind: the same centre, bins and normalisation on the suspect mesh, bit
``n`` = 1 when the bin's mean exceeds 1/2 (I) or its second moment exceeds 1/3 (II).

Embedding moves the centre of gravity a little, and extraction sees the moved centre.
The paper embeds once; here the embedder repeats steps 1-5 on its own output (each pass
starts again from ``k = 1``, so bins that already meet their target are left alone)
until every bin meets its target about the centre of the marked mesh, at most
``max_passes`` times (``max_passes = 1`` is the paper's single pass). A single pass
leaves some bins short of their target about the moved centre (by up to 0.08 on a
2,562-vertex blob, 0.015 on the bunny, sometimes a wrong bit); 2-5 passes meet every
target, which makes extraction without attack exact.

Keys. The paper embeds a given bit string. Here a key (secret ``str``/``bytes``/``int``
through :func:`jaxmark.derive_key`, or a :class:`ChoKey`) gives (a) the default payload,
``n_bits`` fair coins, so that zero-bit detection needs only the key, and (b) with
``scramble=True`` (default) a mask XOR-ed onto the payload before it reaches the bins,
so that any payload (all zeros included) meets the bins as fair coins and cannot be
read without the key. ``scramble=False`` puts payload bit ``n`` into bin ``n`` as the
paper does.

>>> import jaxmark
>>> from jaxmark.baselines import ChoParams, cho2007
>>> v, f = jaxmark.bumpy_blob(subdivisions=4)
>>> mesh = jaxmark.Mesh(vertices=v, faces=f)
>>> params = ChoParams(method="variance", n_bits=32)
>>> marked = cho2007.embed(mesh, "my secret", params=params)
>>> det = cho2007.detect(marked, "my secret", params)
>>> det.ber, det.watermarked, det.log10_pfa < -9
(0.0, True, True)
>>> bool(cho2007.detect(marked, "another key", params).watermarked)
False
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np

from jaxmark.baselines.binomial import ChoDetection, detection_from_bits
from jaxmark.baselines.cho_histogram import (
    apply_k,
    bin_statistic,
    meets_target,
    norm_bins,
    search_k,
)
from jaxmark.baselines.cho_params import (
    CENTRES,
    METHODS,
    ChoKey,
    ChoParams,
    ChoWarning,
    cho_key,
    default_payload,
)
from jaxmark.mesh.mesh_type import Mesh

__all__ = [
    "CENTRES",
    "METHODS",
    "ChoExtraction",
    "ChoKey",
    "ChoParams",
    "ChoTrace",
    "ChoWarning",
    "cho_key",
    "default_payload",
    "detect",
    "detect_many",
    "embed",
    "extract",
    "strength_for_mrms",
]


def _check_mesh(mesh) -> Mesh:
    if not isinstance(mesh, Mesh):
        raise TypeError(f"expected a jaxmark.Mesh, got {type(mesh).__name__}")
    return mesh


def _params(params) -> ChoParams:
    if params is None:
        return ChoParams()
    if not isinstance(params, ChoParams):
        raise TypeError(f"params must be a ChoParams, got {type(params).__name__}")
    return params


# --------------------------------------------------------------------------------------
# public API


@dataclass(frozen=True)
class ChoTrace:
    """What the embedder did (``embed(..., return_trace=True)``).

    Attributes:
        passes: embedding passes run (each about the then-current centre).
        converged: every non-empty bin meets its target about the final centre.
        k_first: (N,) the exponent k of each bin in the first pass (1: left alone).
        statistic: (N,) final bin statistic (mean or second moment; NaN: empty bin).
        margin: (N,) how far past its target each bin ends, ``(s - c) (2b - 1) - alpha``
            (>= 0: target met; NaN: empty bin).
        counts: (N,) vertices per bin at the end.
        empty_bins: bins with no vertex (their bit is not embedded).
        unreached_bins: bins whose target k could not reach within max_iter.
        centre_shift: |final centre - original centre| / (rho_max - rho_min).
    """

    passes: int
    converged: bool
    k_first: np.ndarray
    statistic: np.ndarray
    margin: np.ndarray
    counts: np.ndarray
    empty_bins: tuple[int, ...]
    unreached_bins: tuple[int, ...]
    centre_shift: float


class ChoExtraction(NamedTuple):
    """Blind extraction: ``bits`` (n_bits,) uint8 payload estimate and ``statistic`` (n_bits,)
    the per-bin soft statistic (bin mean for I, second moment for II; NaN: empty bin) of
    which the coded bits are ``statistic > 1/2`` (I) or ``> 1/3`` (II), before the key's
    mask is removed."""

    bits: np.ndarray
    statistic: np.ndarray


def _payload_bits(payload, key: ChoKey, n_bits: int) -> np.ndarray:
    if payload is None:
        return key.streams(n_bits)[0]
    a = np.asarray(payload)
    if a.ndim != 1 or a.size != n_bits:
        raise ValueError(f"payload must be {n_bits} bits (ChoParams.n_bits), got shape {a.shape}")
    if a.dtype == bool:
        return a.astype(np.uint8)
    if not np.issubdtype(a.dtype, np.number) or not np.isin(a, (0, 1)).all():
        raise ValueError("payload must hold only 0 and 1")
    return a.astype(np.uint8)


def _coded(payload: np.ndarray, key: ChoKey, p: ChoParams) -> np.ndarray:
    if not p.scramble:
        return payload
    return payload ^ key.streams(p.n_bits)[1]


def _referenced(mesh: Mesh) -> np.ndarray:
    used = np.bincount(np.asarray(mesh.faces).ravel(), minlength=mesh.n_vertices)
    return np.flatnonzero(used)


def embed(mesh: Mesh, key, payload=None, params: ChoParams | None = None, *, return_trace=False):
    """Embed ``payload`` (``n_bits`` bits; default: the key's) into ``mesh``.

    Args:
        mesh: a :class:`jaxmark.Mesh`.
        key: a secret (``str``/``bytes``/``int``), a JAX PRNG key or a :class:`ChoKey`.
        payload: ``n_bits`` values in {0, 1} (or bools); None: :func:`default_payload`.
        params: :class:`ChoParams` (default ``ChoParams()``: Method I, 64 bits).
        return_trace: also return a :class:`ChoTrace`.

    Returns:
        A Mesh with the same faces, vertex order and attributes (vertex normals are
        marked for recomputation); only vertices referenced by faces move, each along its
        direction from the centre. Warns (:class:`ChoWarning`) when a bin is empty or
        its target is out of reach: those bits are not reliably embedded.
    """
    mesh = _check_mesh(mesh)
    p = _params(params)
    k_mat = cho_key(key)
    bits = _coded(_payload_bits(payload, k_mat, p.n_bits), k_mat, p)
    faces = np.asarray(mesh.faces)
    ref = _referenced(mesh)
    vertices = np.array(mesh.vertices, dtype=np.float64)
    b = norm_bins(vertices, faces, ref, p)
    c0, span = b.centre.copy(), float(b.rho.max() - b.rho.min())
    k_first = None
    unreached: set[int] = set()
    passes = 0
    for _ in range(p.max_passes):
        active = ~meets_target(bin_statistic(b, p.method), bits, p) & (b.counts > 0)
        if not active.any():
            break
        k, reached = search_k(b, bits, active, p)
        unreached.update(int(i) for i in np.flatnonzero(~reached))
        if k_first is None:
            k_first = k
        vertices[ref] = apply_k(b, k, p)
        passes += 1
        b = norm_bins(vertices, faces, ref, p)
    stat = bin_statistic(b, p.method)
    met = meets_target(stat, bits, p)
    margin = (stat - p.neutral) * (2.0 * bits - 1.0) - p.alpha
    empty = tuple(int(i) for i in np.flatnonzero(b.counts == 0))
    if empty:
        warnings.warn(
            f"{len(empty)} of {p.n_bits} norm bins are empty (first: bin {empty[0]}); "
            "their bits are not embedded: use fewer bits",
            ChoWarning,
            stacklevel=2,
        )
    still = sorted(i for i in unreached if not met[i] and b.counts[i] > 0)
    if still:
        warnings.warn(
            f"{len(still)} bins did not reach their target within max_iter={p.max_iter} "
            f"(first: bin {still[0]}); lower alpha or raise max_iter",
            ChoWarning,
            stacklevel=2,
        )
    marked = mesh.with_vertices(vertices)
    if not return_trace:
        return marked
    trace = ChoTrace(
        passes=passes,
        converged=bool(np.all(met | (b.counts == 0))),
        k_first=np.ones(p.n_bits) if k_first is None else k_first,
        statistic=stat,
        margin=margin,
        counts=b.counts.copy(),
        empty_bins=empty,
        unreached_bins=tuple(still),
        centre_shift=float(np.linalg.norm(b.centre - c0) / span),
    )
    return marked, trace


def extract(mesh: Mesh, key, params: ChoParams | None = None) -> ChoExtraction:
    """Blind extraction of the payload from ``mesh`` with ``key`` (see :class:`ChoExtraction`).

    Empty bins (NaN statistic) read as coded bit 0.
    """
    mesh = _check_mesh(mesh)
    p = _params(params)
    k_mat = cho_key(key)
    b = norm_bins(
        np.asarray(mesh.vertices, dtype=np.float64), np.asarray(mesh.faces), _referenced(mesh), p
    )
    stat = bin_statistic(b, p.method)
    with np.errstate(invalid="ignore"):
        coded = (stat > p.neutral).astype(np.uint8)
    bits = coded ^ k_mat.streams(p.n_bits)[1] if p.scramble else coded
    return ChoExtraction(bits=bits, statistic=stat)


def detect(
    mesh: Mesh, key, params: ChoParams | None = None, *, payload=None, pfa: float | None = None
) -> ChoDetection:
    """Zero-bit detection: extracted bits against the embedded ones (default: the key's).

    ``pfa`` defaults to ``params.pfa`` (1e-9). See :class:`ChoDetection`. A perfect match
    of ``n`` bits has false-alarm probability ``2^-n``: below 30 bits no mesh can reach
    1e-9 (the threshold is then ``n_bits + 1``).
    """
    p = _params(params)
    k_mat = cho_key(key)
    reference = _payload_bits(payload, k_mat, p.n_bits)
    ext = extract(mesh, k_mat, p)
    return detection_from_bits(ext.bits, reference, p.pfa if pfa is None else pfa)


def detect_many(
    mesh: Mesh, keys, params: ChoParams | None = None, *, pfa: float | None = None
) -> list[ChoDetection]:
    """:func:`detect` for many keys (each with its default payload) on one mesh.

    The bins and their statistics do not depend on the key (only the mask and the
    payload do), so they are computed once: for H0 trials with many wrong keys.
    """
    mesh = _check_mesh(mesh)
    p = _params(params)
    b = norm_bins(
        np.asarray(mesh.vertices, dtype=np.float64), np.asarray(mesh.faces), _referenced(mesh), p
    )
    with np.errstate(invalid="ignore"):
        coded = (bin_statistic(b, p.method) > p.neutral).astype(np.uint8)
    out = []
    for key in keys:
        payload, mask = cho_key(key).streams(p.n_bits)
        bits = coded ^ mask if p.scramble else coded
        out.append(detection_from_bits(bits, payload, p.pfa if pfa is None else pfa))
    return out


def strength_for_mrms(
    mesh: Mesh,
    key,
    target_mrms: float,
    params: ChoParams | None = None,
    *,
    payload=None,
    rtol: float = 0.02,
    max_iter: int = 30,
    n_samples: int = 100_000,
    seed: int = 0,
    on_unreachable: str = "raise",
    return_search: bool = False,
):
    """The alpha at which embedding gives MRMS ``target_mrms`` (bisection).

    MRMS is :func:`jaxmark.metrics.mrms` (Metro, original first) with ``n_samples``
    samples per surface and ``seed``. Searches alpha in ``(0, alpha_limit)`` until the
    MRMS is within ``rtol`` of the target (see :func:`jaxmark.baselines.find_strength`).
    Returns the alpha (float), or the whole :class:`StrengthSearch` with
    ``return_search``. Raises ValueError when the target is out of reach, unless
    ``on_unreachable="closest"``. The MRMS does not fall to 0 with alpha: bins whose own
    statistic lies on the wrong side of 1/2 (or 1/3) must move whatever alpha is, so
    small targets (MRMS 0.41e-4 for Method I at 64 bits on the bunny) can lie below the
    method's floor; "closest" then returns the smallest alpha tried, 1e-4 of its range.
    """
    from jaxmark.baselines.strength import find_strength

    mesh = _check_mesh(mesh)
    p = _params(params)
    k_mat = cho_key(key)

    def embed_at(alpha: float) -> Mesh:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ChoWarning)
            return embed(mesh, k_mat, payload, replace(p, alpha=float(alpha)))

    limit = p.alpha_limit
    search = find_strength(
        mesh,
        target_mrms,
        embed_at,
        lo=1e-4 * limit,
        hi=min(p.alpha, 0.99 * limit),
        hi_limit=0.99 * limit,
        rtol=rtol,
        max_iter=max_iter,
        n_samples=n_samples,
        seed=seed,
        on_unreachable=on_unreachable,
    )
    return search if return_search else search.strength
