"""The differentiable analysis: coefficients of vertex positions with the charts frozen.

For one :class:`~jaxmark.scheme.analysis.Analysis` (a mesh analysed with a key),
the coefficients of patch k are EXACTLY linear in the spheroidal heights of the
vertices, ``coeffs[k, rows] = B_k @ u[columns_k]``, with
``u = cartesian_to_jacobi(frame.apply(x), eps)[2]``. Keeping the charts (the
matrices B_k) fixed, ``coeffs(x)`` is then a smooth JAX function of the vertex
positions x (n, 3): :class:`DiffAnalysis`.

The normalization frame is either frozen (``frame="frozen"``: the analysis's own)
or recomputed from x as the detector does (``frame="smoothed"``, the default):
hole-filling lift (a fixed sparse matrix), the fixed linear smoothing of
:class:`~jaxmark.mesh.smoothing.Smoother` (a prefactored solve for the implicit
filter, a sparse product for Taubin), then the centroid, PCA axes (``eigh``),
third-moment signs (held, as the cell indices below) and scale of the smoothed
copy, exactly as :func:`~jaxmark.mesh.frame.normalization_frame` computes them.
With it a similarity transform of x leaves ``coeffs(x)`` unchanged, as in the real
detector, and a perturbation's effect on the frame is part of its derivative.

What is not differentiated: the charts themselves (the patch centres, geodesic
distances and angles of the smoothed copy), which the real detector rebuilds.
Callers that move the mesh far re-run the real analysis to refresh them.

:func:`detection_value` is the detector's D_L (eq. 59) as a function of the
coefficients with the lattice cells held fixed: v = 1 - |z (1 - c)| / |qu c| with
qu the lattice point of the cell the coefficient is in (eq. 55), so dv/du' =
-sign(z) (1 - c) / |qu c| (piecewise smooth; the value equals
:func:`jaxmark.scheme.detection_ratio.detection_ratio` exactly).

:func:`normal_rms` is the distortion proxy the tuner and the adversary use: the
area-weighted RMS of the displacement along the vertex normals, over the
bounding-box diagonal (Metro's MRMS measures the same thing for small smooth
displacements; :func:`jaxmark.metrics.mrms` measures the real one afterwards).
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import scipy.sparse as sp

from jaxmark.mesh.frame import Frame, frame_parts
from jaxmark.mesh.smoothing import taubin_pass
from jaxmark.scheme import lattice as _lattice
from jaxmark.scheme.bands import band_masks
from jaxmark.scheme.detection_ratio import band_ratio
from jaxmark.scheme.keys import full_layout
from jaxmark.scheme.tail import threshold_for_pfa_saddlepoint
from jaxmark.spheroidal.coordinates import cartesian_to_jacobi
from jaxmark.spheroidal.legendre import n_coefs
from jaxmark.tune._linear import PrefactoredSolve, bcoo

__all__ = [
    "DetectionValue",
    "DiffAnalysis",
    "JaxFrame",
    "JaxSmoother",
    "detection_value",
    "jax_frame",
    "normal_rms",
    "vertex_normals_areas",
]


#: The frame of :mod:`jaxmark.mesh.frame` (a NamedTuple, so a pytree; its ``apply`` and
#: ``invert`` take JAX arrays as they take numpy ones): centroid (3,), rotation (3, 3)
#: rows the axes, scale (): y = s R (x - c).
JaxFrame = Frame


def jax_frame(vertices, faces) -> JaxFrame:
    """:func:`jaxmark.mesh.frame.normalization_frame` in JAX (differentiable): the same
    :func:`~jaxmark.mesh.frame.frame_parts`, with ``jax.numpy``.

    The two sign choices (third moments) are held at their values; PCA needs
    distinct eigenvalues for its derivative, as the real frame needs them to be
    stable at all.
    """
    t = vertices[faces]
    cross = jnp.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
    area = 0.5 * jnp.sqrt(jnp.sum(cross * cross, axis=1))
    return JaxFrame(*frame_parts(jnp, vertices, t, area))


@jax.tree_util.register_pytree_node_class
class JaxSmoother:
    """The analysis smoothing (:class:`~jaxmark.mesh.smoothing.Smoother`) in JAX.

    "implicit": Y = (D + t (D - A))^{-1} D X, a prefactored solve; "taubin":
    ``iterations`` lambda|mu passes of the umbrella walk, a sparse product.
    """

    def __init__(self, method, operator, deg, lam=0.6, mu=-0.6383, iterations=0):
        self.method = method
        self.operator = operator
        self.deg = deg
        self.lam, self.mu, self.iterations = lam, mu, iterations

    @classmethod
    def from_smoother(cls, smoother) -> JaxSmoother:
        p = smoother.params
        deg = np.asarray(smoother.degrees, dtype=np.float64)
        if p.method == "implicit":
            return cls("implicit", PrefactoredSolve(smoother.system), jnp.asarray(deg))
        if p.method == "taubin":
            walk = sp.csr_matrix(smoother.walk)
            return cls("taubin", bcoo(walk), jnp.asarray(deg), p.lam, p.mu, p.iterations)
        raise ValueError(
            f"smoothing method {p.method!r} depends on the geometry and has no fixed "
            "linear operator; use frame='frozen'"
        )

    def tree_flatten(self):
        return (self.operator, self.deg), (self.method, self.lam, self.mu, self.iterations)

    @classmethod
    def tree_unflatten(cls, aux, children):
        method, lam, mu, iterations = aux
        return cls(method, children[0], children[1], lam, mu, iterations)

    def __call__(self, x):
        if self.method == "implicit":
            return self.operator(self.deg[:, None] * x)

        def body(y, _):
            return taubin_pass(self.operator, y, self.lam, self.mu), None

        y, _ = jax.lax.scan(body, x, None, length=self.iterations)
        return y


def require_smoothed_analysis(params) -> None:
    """ValueError unless ``params.analysis`` is the smoothed one and the lattice the
    paper's: the tuner's differentiable re-analysis and lattice model are those only."""
    if params.analysis != "smoothed":
        raise ValueError(
            "the tuner differentiates the smoothed analysis only; "
            f"Params(analysis={params.analysis!r}) is not supported yet"
        )
    if params.lattice_floor > 0:
        raise ValueError(
            "the tuner models the paper's lattice only; "
            f"Params(lattice_floor={params.lattice_floor!r}) is not supported yet"
        )
    if params.lattice_ceiling > 0:
        raise ValueError(
            "the tuner models the paper's lattice only; "
            f"Params(lattice_ceiling={params.lattice_ceiling!r}) is not supported yet"
        )


@jax.tree_util.register_pytree_node_class
class DiffAnalysis:
    """coeffs(x) for frozen charts; see the module docstring.

    Build with :meth:`build` from an :class:`~jaxmark.scheme.analysis.Analyzer` and
    one or more of its analyses (several analyses, e.g. of many random keys on the
    same mesh, are stacked into one set of patches sharing one frame). Pass it to
    jitted functions as an argument (it is a pytree).

    Attributes:
        columns (P, C) int, matrices (P, R, C): patch p's coefficients are
            ``matrices[p] @ u[columns[p]]`` (padded with zero columns);
        rows (R,): the flat coefficient indices they fill (n >= 1, n + m even).
    """

    def __init__(self, columns, matrices, rows, n_coef, eps, frame, smoother, lift, faces):
        self.columns = columns
        self.matrices = matrices
        self.rows = rows
        self.n_coef = n_coef
        self.eps = eps
        self.frozen_frame = frame
        self.smoother = smoother
        self.lift = lift
        self.faces = faces

    @classmethod
    def build(cls, analyzer, analyses, frame: str = "smoothed") -> DiffAnalysis:
        """From ``analyzer`` and an Analysis (or a list of them, same mesh)."""
        require_smoothed_analysis(analyzer.params)
        if hasattr(analyses, "maps"):
            analyses = [analyses]
        if frame not in ("smoothed", "frozen"):
            raise ValueError(f"frame must be 'smoothed' or 'frozen', not {frame!r}")
        maps = [m for a in analyses for m in a.maps]
        width = max(len(m.columns) for m in maps)
        r = maps[0].matrix.shape[0]
        cols = np.zeros((len(maps), width), dtype=np.int64)
        mats = np.zeros((len(maps), r, width))
        for k, m in enumerate(maps):
            cols[k, : len(m.columns)] = m.columns
            mats[k, :, : len(m.columns)] = m.matrix
        f0 = analyses[0].frame
        frozen = JaxFrame(
            jnp.asarray(f0.centroid), jnp.asarray(f0.rotation), jnp.asarray(float(f0.scale))
        )
        smoother = lift = faces = None
        if frame == "smoothed":
            smoother = JaxSmoother.from_smoother(analyzer.smoother)
            lift = bcoo(analyzer.fill.lift)
            faces = jnp.asarray(analyzer.fill.faces)
        return cls(
            jnp.asarray(cols), jnp.asarray(mats), np.asarray(analyzer.rows),
            n_coefs(analyzer.params.n_high), float(analyzer.params.eps),
            frozen, smoother, lift, faces,
        )  # fmt: skip

    def tree_flatten(self):
        children = (self.columns, self.matrices, self.frozen_frame, self.smoother, self.lift,
                    self.faces)  # fmt: skip
        return children, (tuple(int(i) for i in self.rows), self.n_coef, self.eps)

    @classmethod
    def tree_unflatten(cls, aux, children):
        rows, n_coef, eps = aux
        cols, mats, frame, smoother, lift, faces = children
        return cls(cols, mats, np.asarray(rows), n_coef, eps, frame, smoother, lift, faces)

    @property
    def n_patches(self) -> int:
        return self.columns.shape[0]

    def frame(self, x) -> JaxFrame:
        """The normalization frame of positions x (n, 3) (the frozen one if so built)."""
        if self.smoother is None:
            return self.frozen_frame
        smooth = self.smoother(self.lift @ x)
        return jax_frame(smooth, self.faces)

    def heights(self, x):
        """Spheroidal heights u (n,) of x in its frame (eq. 28)."""
        return cartesian_to_jacobi(self.frame(x).apply(x), self.eps)[2]

    def coeffs_from_heights(self, u):
        """(P, n_coef) coefficients of heights u (n,): linear."""
        vals = jnp.einsum("krc,kc->kr", self.matrices, u[self.columns])
        return full_layout(vals, self.rows, self.n_coef)

    def coeffs(self, x):
        """(P, n_coef) coefficients of positions x (n, 3)."""
        return self.coeffs_from_heights(self.heights(x))


class DetectionValue(NamedTuple):
    """D_L, its threshold for the false-alarm rate, the H0 sigma, and the margin d - T."""

    d_low: jax.Array
    threshold: jax.Array
    sigma: jax.Array
    margin: jax.Array


def detection_value(coeffs, w, c, t_min, n_low: int, n_high: int, pfa: float) -> DetectionValue:
    """D_L of eq. 59 with the lattice cells held fixed (differentiable in ``coeffs``).

    ``coeffs`` (K, n_coef), ``w`` (K, n_coef), ``c`` scalar or (n_coef,). D_L and
    sigma are the detector's own (:func:`jaxmark.scheme.detection_ratio.band_ratio`);
    the threshold is that of ``detect``, the saddlepoint tail's for ``pfa``
    (:func:`jaxmark.scheme.tail.threshold_for_pfa_saddlepoint`) with the weights
    |u'|, held fixed under differentiation (it moves only slowly with them).
    """
    n_max = int(round(np.sqrt(coeffs.shape[-1]))) - 1
    low, _ = band_masks(n_max, n_low, n_high)
    u = coeffs
    s = 1.0 - c * w
    x = u * s
    j = jax.lax.stop_gradient(_lattice.lattice_index(jnp.abs(x), c, t_min))
    sel = jax.lax.stop_gradient((j >= 1) & jnp.asarray(low))
    qu = jax.lax.stop_gradient(_lattice.quantize(x, c, t_min) / s)
    return _band_value(u, qu, c, sel, pfa)


def _band_value(u, qu, c, sel, pfa):
    a = jnp.abs(u)
    den = jnp.where(sel, jnp.abs(qu * c), 1.0)
    ratio = jnp.where(sel, jnp.abs((u - qu) * (1.0 - c)) / den, 0.0)
    _, d, sigma = band_ratio(a, ratio, sel)  # the detector's own D_L and sigma
    # The detector's own threshold (saddlepoint tail of the weighted v); it moves with
    # the weights |u'|, but only slowly, so the gradient holds it fixed.
    thr = jax.lax.stop_gradient(
        threshold_for_pfa_saddlepoint(
            pfa,
            jax.lax.stop_gradient(a),
            sel,
            jax.lax.stop_gradient(jnp.broadcast_to(jnp.asarray(c), a.shape)),
        )
    )
    return DetectionValue(d, thr, sigma, d - thr)


def vertex_normals_areas(vertices, faces):
    """Unit area-weighted vertex normals (n, 3) and barycentric vertex areas (n,), JAX."""
    t = vertices[faces]
    cross = jnp.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
    n = vertices.shape[0]
    acc = jnp.zeros((n, 3)).at[faces.reshape(-1)].add(jnp.repeat(cross, 3, axis=0))
    norm = jnp.sqrt(jnp.sum(acc * acc, axis=1, keepdims=True))
    normals = acc / jnp.where(norm > 0, norm, 1.0)
    fa = 0.5 * jnp.sqrt(jnp.sum(cross * cross, axis=1))
    areas = jnp.zeros(n).at[faces.reshape(-1)].add(jnp.repeat(fa / 3.0, 3))
    return normals, areas


def normal_rms(displacement, normals, areas, diagonal):
    """sqrt(sum a (d . n)^2 / sum a) / diagonal: the MRMS proxy of a displacement (n, 3)."""
    dn = jnp.sum(displacement * normals, axis=1)
    return jnp.sqrt(jnp.sum(areas * dn * dn) / jnp.sum(areas)) / diagonal
