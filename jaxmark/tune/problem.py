"""The frozen tuning problem (:func:`build_problem`): per key, the analysis of the
original mesh with its charts frozen, the map from coefficient offsets to the
vertices' spheroidal heights (the first Gauss-Newton step of the closed-loop
embedder) and the MRMS proxy's quadratic form (step 6 of
:mod:`jaxmark.tune.strengths`); and the proxies of an embedding's distortion."""

from __future__ import annotations

from collections.abc import Sequence

import jax
import jax.numpy as jnp
import numpy as np
import scipy.linalg as sla

from jaxmark.kernel_cache import kernel
from jaxmark.mesh.geometry import vertex_areas
from jaxmark.scheme.analysis import Analyzer
from jaxmark.scheme.embedder import watermarks
from jaxmark.scheme.keys import KeyStreams, key_streams, watermark_mask
from jaxmark.scheme.params import Params
from jaxmark.spheroidal.coordinates import du_direction
from jaxmark.spheroidal.legendre import degrees_orders
from jaxmark.tune.analysis import (
    DiffAnalysis,
    JaxFrame,
    require_smoothed_analysis,
    vertex_normals_areas,
)
from jaxmark.tune.attacks import DiffAttack, paper_attack
from jaxmark.tune.model import embedded_model

__all__ = [
    "KeyProblem",
    "TuneProblem",
    "build_problem",
    "expected_proxy",
    "fit_budget",
    "realized_proxy",
]


@jax.tree_util.register_pytree_node_class
class KeyProblem:
    """What one key's embedding contributes (all arrays; a pytree).

    analysis: DiffAnalysis of the original mesh's charts; u0 (K, n_coef) original
    coefficients; w (K, n_coef) watermarks; x0 (n, 3) original positions;
    cols (C,) the vertices the embedding moves; lam, phi, u (C,) their Jacobi
    coordinates; ht (K R, C) the map from coefficient offsets to du; q (K R, K R)
    the proxy's quadratic form; frame0 the original frame.
    """

    fields = ("analysis", "u0", "w", "x0", "cols", "lam", "phi", "u", "ht", "q", "frame0")

    def __init__(self, *values):
        for name, v in zip(self.fields, values, strict=True):
            setattr(self, name, v)

    def tree_flatten(self):
        return tuple(getattr(self, f) for f in self.fields), None

    @classmethod
    def tree_unflatten(cls, _, children):
        return cls(*children)


@jax.tree_util.register_pytree_node_class
class TuneProblem:
    """Keys, attacks and the scheme's constants (a pytree; static ints in aux).

    Built by :func:`build_problem`. ``degree`` (n_coef,) is each coefficient's n;
    ``tuned`` (N_H + 1,) bool marks the degrees whose strength is optimized;
    ``base`` (N_H + 1,) holds the strengths of the others (and the start).
    """

    def __init__(self, keys, attacks, degree, tuned, base, consts):
        self.keys = list(keys)
        self.attacks = list(attacks)
        self.degree = degree
        self.tuned = tuned
        self.base = base
        self.consts = consts  # dict of static numbers

    def tree_flatten(self):
        children = (self.keys, self.attacks, self.degree)
        aux = (tuple(bool(b) for b in self.tuned), tuple(float(b) for b in self.base),
               tuple(sorted(self.consts.items())))  # fmt: skip
        return children, aux

    @classmethod
    def tree_unflatten(cls, aux, children):
        keys, attacks, degree = children
        tuned, base, consts = aux
        return cls(keys, attacks, degree, np.array(tuned), np.array(base), dict(consts))

    @property
    def n_low(self) -> int:
        return self.consts["n_low"]

    @property
    def n_high(self) -> int:
        return self.consts["n_high"]

    def strengths_by_degree(self, theta):
        """c_n (N_H + 1,) from theta (log c of the tuned degrees, in order)."""
        idx = np.flatnonzero(self.tuned)
        c = jnp.asarray(self.base)
        return c.at[idx].set(jnp.exp(theta))

    def energies(self):
        """E_n (N_H + 1,): expected proxy^2 = sum_n c_n^2 E_n (mean over keys)."""
        out = np.zeros(self.n_high + 1)
        deg = np.asarray(self.degree)
        c_base = jnp.asarray(self.base)[deg]
        for kp in self.keys:
            out += np.asarray(_degree_energy(kp, deg, c_base, self.consts, self.n_high))
        return out / len(self.keys)

    def uniform_proxy(self) -> float:
        """The expected proxy of the base strengths (the budget of 'same distortion')."""
        return float(np.sqrt(np.sum(np.asarray(self.base) ** 2 * self.energies())))


def _degree_energy(kp, deg, c, consts, n_high):
    rows = np.asarray(kp.analysis.rows)
    s = 1.0 - c * kp.w
    moved = (jnp.abs(kp.u0 * s) >= consts["t_min"]) & jnp.asarray(watermark_mask(n_high))
    e = jnp.where(moved, kp.u0**2 / 3.0, 0.0)[:, rows].ravel()
    qd = jnp.diagonal(kp.q)
    per = qd * e
    d = np.tile(deg[rows], kp.u0.shape[0])
    return jnp.zeros(n_high + 1).at[d].add(per)


def expected_proxy(problem: TuneProblem, strengths_by_degree) -> float:
    """Expected MRMS proxy of an embedding with strengths c_n (N_H + 1,)."""
    c = np.asarray(strengths_by_degree, dtype=np.float64)
    return float(np.sqrt(np.sum(c**2 * problem.energies())))


@kernel
def _realized_proxy2(problem, c_deg):
    c = jnp.asarray(c_deg)[problem.degree]
    total = 0.0
    for kp in problem.keys:
        wu, _, _ = embedded_model(kp, c, problem.consts)
        d = (wu - kp.u0)[:, np.asarray(kp.analysis.rows)].reshape(-1)
        total = total + d @ kp.q @ d
    return total / len(problem.keys)


def realized_proxy(problem: TuneProblem, strengths_by_degree) -> float:
    """The MRMS proxy of the first Gauss-Newton step of the real embedding with
    strengths c_n (N_H + 1,), for the problem's keys (root mean square over keys):
    the lattice offsets as they fall for these keys, not their expectation. On the
    fandisk it was within 3% of the Metro MRMS of the closed-loop embedding, the
    expected proxy within 30% (a few degree-1 coefficients dominate the sum)."""
    return float(np.sqrt(_realized_proxy2(problem, jnp.asarray(strengths_by_degree))))


def fit_budget(problem: TuneProblem, strengths_by_degree, budget: float, degrees=None,
               iterations: int = 8) -> np.ndarray:  # fmt: skip
    """Scale c_n on ``degrees`` (default 1..N_L) so that the realized proxy is at most
    ``budget``, and as close to it as the lattice allows (fixed-point iterations on
    the scale; the offsets are re-drawn by the lattice at each scale, so a few
    percent below is typical). Returns c_n (N_H + 1,)."""
    c = np.array(strengths_by_degree, dtype=np.float64)
    idx = np.arange(1, problem.n_low + 1) if degrees is None else np.asarray(degrees)
    best, lowest = None, (np.inf, c.copy())
    for _ in range(iterations):
        r = realized_proxy(problem, c)
        if r <= budget * (1 + 1e-9) and (best is None or r > best[0]):
            best = (r, c.copy())
        if r < lowest[0]:
            lowest = (r, c.copy())
        if abs(r / budget - 1.0) < 1e-3:
            break
        c[idx] = np.clip(c[idx] * budget / r * (0.999 if r > budget else 1.0), 1e-4, 0.5)
    return (best or lowest)[1]


def _streams(key) -> KeyStreams:
    return key if isinstance(key, KeyStreams) else key_streams(key)


def _key_problem(analyzer, x0, streams, params, frame):
    """Freeze one key's analysis of the original positions x0 (analyzer's vertices)."""
    a = analyzer.analyze(x0, streams)
    da = DiffAnalysis.build(analyzer, a, frame=frame)
    w = watermarks(streams, params)[a.patch_ids]
    rows = analyzer.rows
    n_rows = len(rows)
    cols = np.unique(np.concatenate([m.columns for m in a.maps]))
    pos = np.searchsorted(cols, np.arange(len(x0)))
    bmat = np.zeros((len(a.maps) * n_rows, len(cols)))
    for k, m in enumerate(a.maps):
        bmat[k * n_rows : (k + 1) * n_rows, pos[m.columns]] = m.matrix
    mass = vertex_areas(a.frame.apply(x0), analyzer.faces)
    minv = 1.0 / mass[cols]
    gram = (bmat * minv) @ bmat.T
    gram[np.diag_indices_from(gram)] += 1e-14 * np.trace(gram) / len(gram)
    ht = sla.cho_solve(sla.cho_factor(gram), bmat * minv)  # (K R, C): du = d @ ht
    lam, phi, u = (np.asarray(v)[cols] for v in a.jacobi)
    # Proxy: world normal displacement per unit du, area-weighted, over the diagonal.
    nv = vertex_normals_areas(jnp.asarray(x0), jnp.asarray(analyzer.faces))
    normals, areas = (np.asarray(v) for v in nv)
    dirs = np.asarray(du_direction(lam, phi, u, params.eps)) @ a.frame.rotation / a.frame.scale
    g = np.sum(dirs * normals[cols], axis=1)
    diag = float(np.linalg.norm(x0.max(0) - x0.min(0)))
    weight = areas[cols] * g * g / (areas.sum() * diag * diag)
    q = (ht * weight) @ ht.T
    frame0 = JaxFrame(*(jnp.asarray(np.asarray(v, dtype=np.float64)) for v in a.frame))
    return KeyProblem(
        da, jnp.asarray(a.coeffs), jnp.asarray(w), jnp.asarray(x0), jnp.asarray(cols),
        jnp.asarray(lam), jnp.asarray(phi), jnp.asarray(u), jnp.asarray(ht), jnp.asarray(q),
        frame0,
    )  # fmt: skip


def build_problem(
    mesh,
    keys,
    params: Params | None = None,
    *,
    attacks: Sequence[str | DiffAttack] = ("B_noise_0.3", "E_taubin_2"),
    similarity: bool = True,
    granularity: str = "degree",
    include_high: bool = False,
    frame: str = "smoothed",
) -> TuneProblem:
    """The frozen tuning problem for ``mesh`` (a Mesh or (vertices, faces)).

    Args:
        keys: one key or a list (secrets or KeyStreams); their embeddings are
            optimized together (the strengths are shared).
        params: the scheme (its strengths are the start and the fixed values).
        attacks: names for :func:`~jaxmark.tune.attacks.paper_attack` or DiffAttacks.
        similarity: follow each named attack by a random similarity (the paper's
            protocol).
        granularity: "degree" (one c_n per degree n) or "band" (one c for
            n <= N_L; expressible in today's Params as ``strength``).
        include_high: also tune the degrees N_L < n <= N_H (they only cost
            distortion for D_L, so the tuner drives them to ``c_min``).
        frame: "smoothed" (recomputed, differentiable) or "frozen".
    """
    params = Params() if params is None else params
    if granularity not in ("degree", "band"):
        raise ValueError(f"granularity must be 'degree' or 'band', not {granularity!r}")
    if isinstance(mesh, tuple):
        vertices, faces = mesh
    else:
        vertices, faces = mesh.vertices, mesh.faces
    vertices = np.asarray(vertices, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64)
    require_smoothed_analysis(params)
    analyzer = Analyzer(len(vertices), faces, params)
    x0 = np.array(vertices[analyzer.vertices])
    key_list = list(keys) if isinstance(keys, (list, tuple)) else [keys]
    kps = [_key_problem(analyzer, x0, _streams(k), params, frame) for k in key_list]
    atk = [
        a if isinstance(a, DiffAttack) else paper_attack(a, analyzer.faces, len(x0), similarity)
        for a in attacks
    ]
    n_deg, _ = degrees_orders(params.n_high)
    base = np.where(np.arange(params.n_high + 1) <= params.n_low, params.strength, params.c_high)
    tuned = np.zeros(params.n_high + 1, dtype=bool)
    if granularity == "degree":
        tuned[1 : params.n_low + 1] = True
        if include_high:
            tuned[params.n_low + 1 :] = True
    consts = dict(
        n_low=params.n_low, n_high=params.n_high, t_min=params.t_min, pfa=params.pfa,
        eps=params.eps, granularity=granularity, include_high=bool(include_high),
    )  # fmt: skip
    return TuneProblem(kps, atk, jnp.asarray(n_deg), tuned, base, consts)
