"""Per-degree embedding strengths c_n tuned by gradient ascent on the detection margin.

The model the tuner differentiates (one mesh, one or more keys; everything that
the real embedder and detector would rebuild is frozen at the original mesh):

1. **Embedding.** The lattice of strengths c moves the original coefficients u0
   (those with |u0 (1 - c w)| >= t_min) to wu = Q[u0 (1 - c w)] / (1 - c w)
   (eq. 49). The offset wu - u0 is about c |u0| times a pseudo-random number in
   [-1, 1] that jumps whenever c changes by a fraction of a cell; it is
   reparameterized as wu = u0 + c * xi with xi = (wu - u0) / c computed at the
   current c and held (a straight-through estimator of the lattice).
2. **Displacement.** The mesh that carries wu is the first Gauss-Newton step of the
   closed-loop embedder (:class:`jaxmark.scheme.embedder.GramSolver`): the
   minimum-norm change of the vertices' spheroidal heights, du = H (wu - u0),
   with H = M^-1 B^T (B M^-1 B^T)^-1 for the frozen charts (precomputed), moved
   along u as the embedder moves them.
3. **Attacks.** Each differentiable attack (:mod:`jaxmark.tune.attacks`) is
   applied to the marked positions, with fresh random draws at every step, and
   the suspect coefficients are u' = wu + [a(x') - a(x_marked)], a the
   differentiable analysis (:class:`~jaxmark.tune.analysis.DiffAnalysis`, frame
   recomputed, charts frozen).
4. **Detection.** D_L (eq. 59) with the cell index held fixed relative to the
   embedded cell: qu = wu exp((j' - j) L(c)), j and j' the embedded and the
   detected cells, L(c) = log((1 + c) / (1 - c)) -- so dv/dc sees the cell width,
   not the (meaningless) position of the j-th lattice point for a changed c. The
   margin is D_L - T, T the threshold for ``params.pfa``.
5. **Objective.** (1 - worst) * mean over attacks + worst * soft-min over attacks
   (temperature ``temperature``), maximized with an optax optimizer over
   theta = log c_n for the tuned degrees.
6. **Budget.** The distortion proxy is the area-weighted RMS of the displacement
   normal to the surface over the bounding-box diagonal
   (:func:`~jaxmark.tune.analysis.normal_rms`); for the linear step it is
   sqrt(d^T Q d), d = wu - u0, Q precomputed, and its expectation over the
   lattice offsets (E d_j^2 = c_j^2 u0_j^2 / 3) is a quadratic form in c. The
   tuned strengths are exp(theta) scaled onto {expected proxy = budget} (exact
   for a quadratic form), inside the differentiated function, so that the
   gradient trades each degree's gain against its cost. The real MRMS is
   measured afterwards with :func:`jaxmark.metrics.mrms` on real embeddings
   (see ``benchmarks/bench_tune.py``).

API (optax's init/update style)::

    problem = build_problem(mesh, keys, params, attacks=["B_noise_0.3", "E_taubin_2"])
    tuner = StrengthTuner(problem, adam(0.05), budget=problem.uniform_proxy())
    state = tuner.init(seed=0)
    for _ in range(60):
        state, info = tuner.update(state)      # one jitted step
    tuned = tuner.result(state)                # TunedStrengths

or all at once with a progress bar: ``tuned = tune(mesh, keys, params, ...)``.
:class:`TunedStrengths` saves to and loads from JSON and gives the ``Params``
override (``strengths_by_degree``) that ``embed`` and ``detect`` take.
"""

from __future__ import annotations

import dataclasses
import functools
import json
from collections.abc import Sequence
from pathlib import Path
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import optax
import scipy.linalg as sla

from jaxmark.mesh.geometry import vertex_areas
from jaxmark.scheme import lattice as _lattice
from jaxmark.scheme.analysis import Analyzer
from jaxmark.scheme.embedder import watermarks
from jaxmark.scheme.keys import KeyStreams, key_streams, watermark_mask
from jaxmark.scheme.params import Params
from jaxmark.scheme.statistics import band_masks
from jaxmark.spheroidal.coordinates import du_direction, jacobi_to_cartesian
from jaxmark.spheroidal.legendre import degrees_orders
from jaxmark.tune._progress import progress
from jaxmark.tune.analysis import DiffAnalysis, JaxFrame, _band_value, vertex_normals_areas
from jaxmark.tune.attacks import DiffAttack, paper_attack

__all__ = [
    "FORMAT",
    "KeyProblem",
    "StrengthTuner",
    "TuneProblem",
    "TunedStrengths",
    "TunerState",
    "build_problem",
    "expected_proxy",
    "fit_budget",
    "realized_proxy",
    "tune",
]

FORMAT = "jaxmark.tune.strengths/1"


# ---------------------------------------------------------------------------
# The frozen problem
# ---------------------------------------------------------------------------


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


@jax.jit
def _realized_proxy2(problem, c_deg):
    c = jnp.asarray(c_deg)[problem.degree]
    total = 0.0
    for kp in problem.keys:
        wu, _, _ = _embedded(kp, c, problem.consts)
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


# ---------------------------------------------------------------------------
# The differentiable objective
# ---------------------------------------------------------------------------


def _band_params(problem):
    """theta -> c_n for granularity 'band' (theta: [low] or [low, high])."""
    n = np.arange(problem.n_high + 1)

    def expand(theta):
        c = jnp.asarray(problem.base)
        c = jnp.where(jnp.asarray((n >= 1) & (n <= problem.n_low)), jnp.exp(theta[0]), c)
        if theta.shape[0] > 1:
            c = jnp.where(jnp.asarray(n > problem.n_low), jnp.exp(theta[1]), c)
        return c

    return expand


def strengths_from_theta(problem: TuneProblem, theta):
    """c_n (N_H + 1,) for the tuner's parameters theta."""
    if problem.consts["granularity"] == "band":
        return _band_params(problem)(theta)
    return problem.strengths_by_degree(theta)


def initial_theta(problem: TuneProblem):
    base = np.asarray(problem.base)
    if problem.consts["granularity"] == "band":
        vals = [base[1]] + ([base[-1]] if problem.consts["include_high"] else [])
        return jnp.log(jnp.asarray(vals))
    return jnp.log(jnp.asarray(base[problem.tuned]))


def _marked_positions(kp, delta, eps):
    rows = np.asarray(kp.analysis.rows)
    du = delta[:, rows].reshape(-1) @ kp.ht
    moved = kp.frame0.invert(jacobi_to_cartesian(kp.lam, kp.phi, kp.u + du, eps))
    return kp.x0.at[kp.cols].set(moved)


def _embedded(kp, c, consts):
    """(wu, moved, j0): the reparameterized embedded coefficients (see module doc)."""
    n_high = consts["n_high"]
    mask = jnp.asarray(watermark_mask(n_high))
    wu_act, moved = _lattice.embed_coefficients(kp.u0, kp.w, c, consts["t_min"], mask)
    wu_act = jax.lax.stop_gradient(wu_act)
    moved = jax.lax.stop_gradient(moved)
    xi = jax.lax.stop_gradient(jnp.where(moved, (wu_act - kp.u0) / c, 0.0))
    s = 1.0 - c * kp.w
    j0 = jax.lax.stop_gradient(_lattice.lattice_index(jnp.abs(wu_act * s), c, consts["t_min"]))
    return kp.u0 + c * xi, moved, j0


def _tuned_detection(u_att, wu, moved, j0, c, w, consts):
    t_min = consts["t_min"]
    n_max = consts["n_high"]
    low, _ = band_masks(n_max, consts["n_low"], n_max)
    s = 1.0 - c * w
    x = u_att * s
    j1 = jax.lax.stop_gradient(_lattice.lattice_index(jnp.abs(x), c, t_min))
    sel = jax.lax.stop_gradient((j1 >= 1) & jnp.asarray(low))
    q_actual = jax.lax.stop_gradient(_lattice.quantize(x, c, t_min) / s)
    same_side = jnp.sign(jax.lax.stop_gradient(u_att)) == jnp.sign(jax.lax.stop_gradient(wu))
    rel = wu * jnp.exp((j1 - j0).astype(jnp.float64) * _lattice.log_ratio(c))
    qu = jnp.where(moved & same_side & (j0 >= 1), rel, q_actual)
    return _band_value(u_att, qu, c, sel, consts["pfa"])


def margins(problem: TuneProblem, c_deg, key, n_samples: int = 1):
    """Margins D_L - T (n_attacks,) for strengths c_n (N_H + 1,), mean over keys and
    samples, and the realized proxy of the embeddings."""
    consts = problem.consts
    c = jnp.asarray(c_deg)[problem.degree]
    out = jnp.zeros(len(problem.attacks))
    proxy2 = 0.0
    for ik, kp in enumerate(problem.keys):
        wu, moved, j0 = _embedded(kp, c, consts)
        delta = wu - kp.u0
        rows = np.asarray(kp.analysis.rows)
        dflat = delta[:, rows].reshape(-1)
        proxy2 = proxy2 + dflat @ kp.q @ dflat
        xm = _marked_positions(kp, delta, consts["eps"])
        cm = kp.analysis.coeffs(xm)
        for ia, attack in enumerate(problem.attacks):
            acc = 0.0
            for i in range(n_samples if attack.random else 1):
                k = jax.random.fold_in(jax.random.fold_in(jax.random.fold_in(key, ik), ia), i)
                ua = kp.analysis.coeffs(attack(xm, k))
                u_att = wu + (ua - cm)
                acc = acc + _tuned_detection(u_att, wu, moved, j0, c, kp.w, consts).margin
            out = out.at[ia].add(acc / (n_samples if attack.random else 1))
    return out / len(problem.keys), jnp.sqrt(proxy2 / len(problem.keys))


def objective(margin_values, worst: float, temperature: float):
    """(1 - worst) mean + worst * soft-min (temperature) of the per-attack margins."""
    mean = jnp.mean(margin_values)
    soft_min = -temperature * jax.nn.logsumexp(-margin_values / temperature)
    soft_min = soft_min + temperature * jnp.log(margin_values.shape[0])  # = min for equal ones
    return (1.0 - worst) * mean + worst * soft_min


# ---------------------------------------------------------------------------
# init / update
# ---------------------------------------------------------------------------


class TunerState(NamedTuple):
    """theta (log c of the tuned degrees), the optimizer's state, the PRNG key, the step."""

    theta: jax.Array
    opt_state: optax.OptState
    key: jax.Array
    step: jax.Array


class StepInfo(NamedTuple):
    """After one update: the objective, per-attack margins, expected and realized proxies,
    and the strengths c_n (N_H + 1,) reached."""

    objective: jax.Array
    margins: jax.Array
    expected_proxy: jax.Array
    realized_proxy: jax.Array
    strengths: jax.Array


def _tuned_mask(problem) -> np.ndarray:
    if problem.consts["granularity"] == "band":
        n = np.arange(problem.n_high + 1)
        m = (n >= 1) & (n <= problem.n_low)
        if problem.consts["include_high"]:
            m = m | (n > problem.n_low)
        return m
    return np.asarray(problem.tuned)


def budget_strengths(problem, theta, budget, energies, c_min, c_max):
    """c_n (N_H + 1,) for theta: the tuned strengths exp(theta) scaled so that the
    expected proxy equals ``budget`` (then clipped to [c_min, c_max], which can only
    leave it below), so that the gradient sees what each degree costs."""
    mask = jnp.asarray(_tuned_mask(problem))
    c = strengths_from_theta(problem, theta)
    fixed = jnp.sum(jnp.where(mask, 0.0, c**2 * energies))
    free = jnp.sum(jnp.where(mask, c**2 * energies, 0.0))
    room = jnp.maximum(budget**2 - fixed, 1e-30)
    scaled = c * jnp.sqrt(room / jnp.maximum(free, 1e-300))
    return jnp.where(mask, jnp.clip(scaled, c_min, c_max), c)


@functools.partial(jax.jit, static_argnames=("optimizer", "hyper"))
def _update(problem, state, budget, energies, *, optimizer, hyper):
    worst, temperature, n_samples, c_min, c_max = hyper

    def loss(theta, key):
        c = budget_strengths(problem, theta, budget, energies, c_min, c_max)
        m, proxy = margins(problem, c, key, n_samples)
        return -objective(m, worst, temperature), (m, proxy)

    key, sub = jax.random.split(state.key)
    (val, (m, proxy)), grad = jax.value_and_grad(loss, has_aux=True)(state.theta, sub)
    updates, opt_state = optimizer.update(grad, state.opt_state, state.theta)
    theta = optax.apply_updates(state.theta, updates)
    c = budget_strengths(problem, theta, budget, energies, c_min, c_max)
    info = StepInfo(-val, m, jnp.sqrt(jnp.sum(c**2 * energies)), proxy, c)
    return TunerState(theta, opt_state, key, state.step + 1), info


@functools.partial(jax.jit, static_argnames=("n_samples",))
def _evaluate_c(problem, c_deg, key, *, n_samples):
    return margins(problem, c_deg, key, n_samples)


@functools.lru_cache(maxsize=16)
def adam(learning_rate: float) -> optax.GradientTransformation:
    """``optax.adam(learning_rate)``, one object per rate (so that jitted steps are reused)."""
    return optax.adam(learning_rate)


class StrengthTuner:
    """Tune strengths for a :class:`TuneProblem` (optax's init/update style).

    Args:
        problem: from :func:`build_problem`.
        optimizer: an optax GradientTransformation on theta = log c (default
            ``adam(0.05)``). It is a static argument of the jitted step: reuse one
            object to reuse the compiled step.
        budget: the expected MRMS proxy allowed (default: that of the base
            strengths, i.e. "the same distortion as the start").
        worst: weight of the worst case (soft-min over attacks) in the objective
            (0: the expected case, the mean over attacks).
        temperature: of the soft-min, in margin units.
        n_samples: random draws per random attack per step.
        c_min, c_max: bounds of every tuned strength.
    """

    def __init__(self, problem, optimizer=None, *, budget=None, worst=0.0, temperature=0.02,
                 n_samples=1, c_min=1e-3, c_max=0.2):  # fmt: skip
        self.problem = problem
        self.optimizer = adam(0.05) if optimizer is None else optimizer
        self.budget = float(problem.uniform_proxy() if budget is None else budget)
        self.worst, self.temperature = float(worst), float(temperature)
        self.n_samples = int(n_samples)
        self.c_min, self.c_max = float(c_min), float(c_max)
        self._energies = jnp.asarray(problem.energies())
        self._hyper = (self.worst, self.temperature, self.n_samples, self.c_min, self.c_max)

    def strengths(self, theta):
        """c_n (N_H + 1,) for theta within the budget (see :func:`budget_strengths`)."""
        return budget_strengths(self.problem, theta, self.budget, self._energies, self.c_min,
                                self.c_max)  # fmt: skip

    def init(self, seed: int = 0) -> TunerState:
        theta = initial_theta(self.problem)
        return TunerState(theta, self.optimizer.init(theta), jax.random.key(seed), jnp.array(0))

    def update(self, state: TunerState):
        """One jitted step: gradient of the objective and the optimizer's update.
        Returns (new state, :class:`StepInfo`)."""
        return _update(self.problem, state, self.budget, self._energies,
                       optimizer=self.optimizer, hyper=self._hyper)  # fmt: skip

    def evaluate(self, theta, seed: int = 0):
        """Per-attack margins and the realized proxy at theta (fresh draws from ``seed``)."""
        c = self.strengths(theta)
        m, proxy = _evaluate_c(self.problem, c, jax.random.key(seed), n_samples=self.n_samples)
        return np.asarray(m), float(proxy)

    def result(self, state: TunerState, history=None, **info) -> TunedStrengths:
        c = np.asarray(self.strengths(state.theta))
        return TunedStrengths(
            strengths_by_degree=tuple(float(v) for v in c),
            n_low=self.problem.n_low,
            n_high=self.problem.n_high,
            granularity=self.problem.consts["granularity"],
            budget=self.budget,
            expected_proxy=expected_proxy(self.problem, c),
            info={"attacks": [a.name for a in self.problem.attacks], "worst": self.worst,
                  "steps": int(state.step), **info,
                  **({"history": history} if history is not None else {})},
        )  # fmt: skip


# ---------------------------------------------------------------------------
# The result
# ---------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class TunedStrengths:
    """Tuned c_n for n = 0..N_H (entry 0 is never used: (0, 0) is not watermarked).

    ``params(base)`` gives the Params that ``embed`` and ``detect`` take: for
    granularity "band" its ``strength``/``strength_high``; for "degree" its
    ``strengths_by_degree``. ``save``/``load``: JSON.
    """

    strengths_by_degree: tuple
    n_low: int
    n_high: int
    granularity: str = "degree"
    budget: float = float("nan")
    expected_proxy: float = float("nan")
    base_params: dict | None = None
    info: dict = dataclasses.field(default_factory=dict)

    def __post_init__(self):
        c = self.strengths_by_degree
        if len(c) != self.n_high + 1:
            raise ValueError(f"need {self.n_high + 1} strengths (n = 0..N_H), got {len(c)}")
        if not all(0.0 < float(v) < 1.0 for v in c):
            raise ValueError("every strength must lie in (0, 1)")

    # -- what the scheme takes -----------------------------------------
    def strengths(self) -> np.ndarray:
        """c_nm for every flat coefficient index ((N_H + 1)^2,), like embedder.strengths."""
        n, _ = degrees_orders(self.n_high)
        return np.asarray(self.strengths_by_degree, dtype=np.float64)[n]

    def overrides(self) -> dict:
        """The Params fields to set: band -> strength(/strength_high); degree ->
        strengths_by_degree."""
        c = self.strengths_by_degree
        if self.granularity == "band":
            return {"strength": float(c[1]), "strength_high": float(c[-1])}
        return {"strengths_by_degree": tuple(float(v) for v in c)}

    def params(self, base: Params | None = None) -> Params:
        """The Params with these strengths (``base``: the saved base params, else defaults)."""
        if base is None:
            base = Params.from_dict(self.base_params) if self.base_params else Params()
        if (base.n_low, base.n_high) != (self.n_low, self.n_high):
            raise ValueError(
                f"tuned for N_L={self.n_low}, N_H={self.n_high}; params have "
                f"N_L={base.n_low}, N_H={base.n_high}"
            )
        return base.replace(**self.overrides())

    def scaled(self, factor: float, degrees=None) -> TunedStrengths:
        """The same shape scaled by ``factor`` (on ``degrees``, default the low band)."""
        c = np.array(self.strengths_by_degree, dtype=np.float64)
        idx = np.arange(1, self.n_low + 1) if degrees is None else np.asarray(degrees)
        c[idx] *= factor
        return dataclasses.replace(self, strengths_by_degree=tuple(float(v) for v in c))

    # -- JSON ---------------------------------------------------------------
    def to_json(self) -> str:
        d = dataclasses.asdict(self)
        d["strengths_by_degree"] = list(d["strengths_by_degree"])
        return json.dumps({"format": FORMAT, **d}, indent=1, default=_json_default)

    @classmethod
    def from_json(cls, text: str) -> TunedStrengths:
        d = json.loads(text)
        fmt = d.pop("format", None)
        if fmt != FORMAT:
            raise ValueError(f"not a {FORMAT} file (format {fmt!r})")
        d["strengths_by_degree"] = tuple(float(v) for v in d["strengths_by_degree"])
        names = {f.name for f in dataclasses.fields(cls)}
        return cls(**{k: v for k, v in d.items() if k in names})

    def save(self, path) -> Path:
        path = Path(path)
        tmp = path.with_name(path.name + ".tmp")
        tmp.write_text(self.to_json() + "\n", encoding="utf-8")
        tmp.replace(path)
        return path

    @classmethod
    def load(cls, path) -> TunedStrengths:
        return cls.from_json(Path(path).read_text(encoding="utf-8"))


def _json_default(o):
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"cannot write {type(o).__name__} to JSON")


# ---------------------------------------------------------------------------
# All at once
# ---------------------------------------------------------------------------


def tune(
    mesh,
    keys,
    params: Params | None = None,
    *,
    attacks: Sequence[str] = ("B_noise_0.3", "E_taubin_2"),
    steps: int = 60,
    learning_rate: float = 0.05,
    budget: float | None = None,
    worst: float = 0.0,
    n_samples: int = 1,
    granularity: str = "degree",
    include_high: bool = False,
    seed: int = 0,
    progress_bar: bool = True,
    problem: TuneProblem | None = None,
) -> TunedStrengths:
    """Tune per-degree strengths for ``mesh`` and ``keys`` (see the module docstring).

    ``budget``: the realized MRMS proxy of the embedding for these keys
    (:func:`realized_proxy`; default: that of ``params``' strengths, i.e. the
    same distortion as the start). The optimizer trades the degrees against each
    other with the expected proxy (smooth in c) at the matching level; the result
    is then scaled on the tuned degrees to the realized budget (:func:`fit_budget`).
    ``worst``: weight of the worst case over the attacks (0: expected case only).
    Returns the strengths after the last step, with the history and the margins
    at the start and at the end (on the same draws) in ``info``. Reproducible: the
    same arguments give the same result.
    """
    params = Params() if params is None else params
    if problem is None:
        problem = build_problem(mesh, keys, params, attacks=attacks, granularity=granularity,
                                include_high=include_high)  # fmt: skip
    base = np.asarray(problem.base)
    realized_base = realized_proxy(problem, base)
    budget = realized_base if budget is None else float(budget)
    expected_budget = expected_proxy(problem, base) * budget / realized_base
    tuner = StrengthTuner(problem, adam(float(learning_rate)), budget=expected_budget,
                          worst=worst, n_samples=n_samples)  # fmt: skip
    state = tuner.init(seed)
    m0, _ = tuner.evaluate(state.theta, seed=seed + 1)
    hist = {"objective": [], "expected_proxy": [], "margins": [], "strengths": []}
    bar = progress(steps, "tune strengths", progress_bar)
    for _ in range(steps):
        state, info = tuner.update(state)
        obj = float(info.objective)
        hist["objective"].append(obj)
        hist["expected_proxy"].append(float(info.expected_proxy))
        hist["margins"].append([float(v) for v in info.margins])
        hist["strengths"].append([float(v) for v in info.strengths])
        bar.set_postfix_str(f"objective {obj:.4f}")
        bar.update()
    bar.close()
    # Meet the realized budget; the start and the end on the same draws.
    c_end = np.asarray(tuner.strengths(state.theta))
    idx = np.flatnonzero(_tuned_mask(problem))
    c_fit = fit_budget(problem, c_end, budget, degrees=idx)
    final_m, _ = _evaluate_c(problem, jnp.asarray(c_fit), jax.random.key(seed + 1),
                             n_samples=tuner.n_samples)  # fmt: skip
    out = tuner.result(
        state,
        history=hist,
        start_margins=[float(v) for v in m0],
        final_margins=[float(v) for v in np.asarray(final_m)],
        seed=seed,
        realized_proxy=realized_proxy(problem, c_fit),
        realized_proxy_start=realized_base,
    )
    out = dataclasses.replace(
        out, strengths_by_degree=tuple(float(v) for v in c_fit), budget=budget,
        expected_proxy=expected_proxy(problem, c_fit),
    )  # fmt: skip
    return dataclasses.replace(out, base_params=params.to_dict())
