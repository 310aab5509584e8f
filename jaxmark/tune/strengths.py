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
from collections.abc import Sequence
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import optax

from jaxmark.kernel_cache import kernel
from jaxmark.scheme.params import Params
from jaxmark.tune._progress import progress
from jaxmark.tune.model import budget_strengths, initial_theta, margins, objective, tuned_mask
from jaxmark.tune.problem import (
    KeyProblem,
    TuneProblem,
    build_problem,
    expected_proxy,
    fit_budget,
    realized_proxy,
)
from jaxmark.tune.tuned import FORMAT, TunedStrengths

__all__ = [
    "FORMAT",
    "KeyProblem",
    "StepInfo",
    "StrengthTuner",
    "TuneProblem",
    "TunedStrengths",
    "TunerState",
    "adam",
    "build_problem",
    "expected_proxy",
    "fit_budget",
    "realized_proxy",
    "tune",
]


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


@functools.partial(kernel, static_argnames=("optimizer", "hyper"))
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


@functools.partial(kernel, static_argnames=("n_samples",))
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
    idx = np.flatnonzero(tuned_mask(problem))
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
