"""The tuner's differentiable model of one embedding and its detection (steps 1, 4 and
5 of :mod:`jaxmark.tune.strengths`): the reparameterized lattice embedding, the marked
positions of its first Gauss-Newton step, the detection ratio with the cells held
relative to the embedded ones, the margins under the problem's attacks and the
objective; and the map from the optimizer's theta to the strengths c_n within the
budget."""

from __future__ import annotations

from typing import TYPE_CHECKING

import jax
import jax.numpy as jnp
import numpy as np

from jaxmark.scheme import lattice as _lattice
from jaxmark.scheme.bands import band_masks
from jaxmark.scheme.keys import watermark_mask
from jaxmark.spheroidal.coordinates import jacobi_to_cartesian
from jaxmark.tune.analysis import _band_value

if TYPE_CHECKING:
    from jaxmark.tune.problem import TuneProblem

__all__ = [
    "budget_strengths",
    "detection_model",
    "embedded_model",
    "initial_theta",
    "margins",
    "objective",
    "strengths_from_theta",
    "tuned_mask",
]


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


def embedded_model(kp, c, consts):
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


def detection_model(u_att, wu, moved, j0, c, w, consts):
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
        wu, moved, j0 = embedded_model(kp, c, consts)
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
                acc = acc + detection_model(u_att, wu, moved, j0, c, kp.w, consts).margin
            out = out.at[ia].add(acc / (n_samples if attack.random else 1))
    return out / len(problem.keys), jnp.sqrt(proxy2 / len(problem.keys))


def objective(margin_values, worst: float, temperature: float):
    """(1 - worst) mean + worst * soft-min (temperature) of the per-attack margins."""
    mean = jnp.mean(margin_values)
    soft_min = -temperature * jax.nn.logsumexp(-margin_values / temperature)
    soft_min = soft_min + temperature * jnp.log(margin_values.shape[0])  # = min for equal ones
    return (1.0 - worst) * mean + worst * soft_min


def tuned_mask(problem) -> np.ndarray:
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
    mask = jnp.asarray(tuned_mask(problem))
    c = strengths_from_theta(problem, theta)
    fixed = jnp.sum(jnp.where(mask, 0.0, c**2 * energies))
    free = jnp.sum(jnp.where(mask, c**2 * energies, 0.0))
    room = jnp.maximum(budget**2 - fixed, 1e-30)
    scaled = c * jnp.sqrt(room / jnp.maximum(free, 1e-300))
    return jnp.where(mask, jnp.clip(scaled, c_min, c_max), c)
