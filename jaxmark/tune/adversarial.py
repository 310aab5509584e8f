"""Gradient-based removal attacks on a watermarked mesh, and what they cost in MRMS.

Both attacks move every vertex of the analysed component along its unit normal,
x = x_m + h n, and run projected gradient descent on h inside a distortion budget:
``norm="mrms"``: the area-weighted RMS of h over the bounding-box diagonal (the
MRMS proxy, :func:`~jaxmark.tune.analysis.normal_rms`) at most ``budget``;
``norm="hausdorff"``: |h| at most ``budget`` times the diagonal. The charts of the
analysis are frozen at the marked mesh (the frame is recomputed); the verdict is
the real detector's (:func:`jaxmark.detect`) on the perturbed mesh, and the
distortion reported is the real MRMS (:func:`jaxmark.metrics.mrms`).

The optimizer is optax's SGD (momentum 0.5, cosine-decayed step) on the
steepest-descent direction of the budget's norm (:func:`steepest_descent`), then
the projection back into the budget.

* :func:`white_box` -- with the key (the worst case a key holder could do):
  minimizes D_L - T (eq. 59 with the lattice cells held fixed,
  :func:`~jaxmark.tune.analysis.detection_value`).
* :func:`no_key` -- without the key. The attacker knows the scheme and its public
  parameters (c, t_min, N_L), not the key: it analyses the marked mesh with
  ``n_keys`` random keys (random patch layouts) and treats each layout's current
  coefficients u_ref as lattice points. ``surrogate="expected_ratio"`` minimizes
  the D_L those layouts would predict, 1 - sum |u'| tri(rho) / sum |u'| with
  rho = (u' - u_ref) / (c |u_ref|) and tri the triangle wave of period 2 (the
  distance to the nearest lattice point in cell half-widths, which is what v of
  eq. 60 measures whatever w is); ``surrogate="energy"`` maximizes the mean of
  min(rho^2, 1), the low-degree energy moved, in cell widths.
* :func:`minimal_budget` -- the smallest budget (geometric bisection) at which an
  attack defeats the real detector; :func:`noise_threshold` and
  :func:`taubin_threshold` the same for the exact noise and Taubin attacks;
  :func:`compare` puts them side by side, with noise and smoothing at the MRMS
  the adversaries need.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import jax
import jax.numpy as jnp
import numpy as np
import optax

from jaxmark.attacks import ATTACKS
from jaxmark.kernel_cache import kernel
from jaxmark.mesh.mesh_type import Mesh
from jaxmark.metrics import mrms as metro_mrms
from jaxmark.scheme import embedder as _embedder
from jaxmark.scheme.analysis import Analyzer
from jaxmark.scheme.bands import band_masks
from jaxmark.scheme.keys import KeyStreams, key_streams
from jaxmark.scheme.params import Params
from jaxmark.scheme.watermark import detect
from jaxmark.tune._progress import progress
from jaxmark.tune.analysis import (
    DiffAnalysis,
    detection_value,
    require_smoothed_analysis,
    vertex_normals_areas,
)

__all__ = [
    "AdversarialResult",
    "compare",
    "minimal_budget",
    "no_key",
    "noise_threshold",
    "taubin_threshold",
    "white_box",
]


@dataclass
class AdversarialResult:
    """One perturbation: the mesh, the budget, what the model and the detector say.

    ``proxy``: the achieved MRMS proxy; ``mrms``: the real (Metro) MRMS against
    the input mesh (None when not measured); ``model_value``: the attack's own
    objective at the end (D_L - T for the white box, the surrogate otherwise);
    ``detection``: the real detector's verdict with the true key (None without one).
    """

    mode: str
    norm: str
    budget: float
    mesh: Mesh
    proxy: float
    model_value: float
    detection: object = None
    mrms: float | None = None
    history: list = field(default_factory=list)
    z: np.ndarray | None = None  # the normalized perturbation (warm start for a rerun)

    @property
    def defeated(self) -> bool | None:
        return None if self.detection is None else not self.detection.watermarked

    def summary(self) -> dict:
        d = self.detection
        return {
            "mode": self.mode, "norm": self.norm, "budget": self.budget, "proxy": self.proxy,
            "mrms": self.mrms, "model_value": self.model_value,
            "d_low": None if d is None else d.d_low,
            "threshold": None if d is None else d.threshold_low,
            "defeated": self.defeated,
        }  # fmt: skip


def _streams(key) -> KeyStreams:
    return key if isinstance(key, KeyStreams) else key_streams(key)


class _Setup:
    """The marked mesh's analysed component, normals, areas and diagonal."""

    def __init__(self, mesh: Mesh, params: Params):
        self.mesh = mesh
        self.params = params
        require_smoothed_analysis(params)
        self.analyzer = Analyzer(mesh.n_vertices, np.asarray(mesh.faces), params)
        self.x = np.array(mesh.vertices[self.analyzer.vertices], dtype=np.float64)
        n, a = vertex_normals_areas(jnp.asarray(self.x), jnp.asarray(self.analyzer.faces))
        self.normals, self.areas = np.asarray(n), np.asarray(a)
        self.diag = float(np.linalg.norm(self.x.max(0) - self.x.min(0)))

    def mesh_with(self, x):
        out = np.array(self.mesh.vertices)
        out[self.analyzer.vertices] = np.asarray(x)
        return self.mesh.with_vertices(out)

    def proxy(self, h) -> float:
        h = np.asarray(h)
        return float(np.sqrt(np.sum(self.areas * h * h) / self.areas.sum()) / self.diag)


def _project(z, weights, norm):
    if norm == "hausdorff":
        return jnp.clip(z, -1.0, 1.0)
    r = jnp.sqrt(jnp.sum(weights * z * z))
    return z * jnp.minimum(1.0, 1.0 / jnp.maximum(r, 1e-300))


def steepest_descent(weights, norm: str) -> optax.GradientTransformation:
    """Steepest-descent directions for the budget's norm (an optax transformation):
    for the area-weighted L2 ball, W^-1 g / ||g||_{W^-1}; for the L-infinity box
    (Hausdorff), sign(g)."""

    def update(g, state, params=None):
        if norm == "hausdorff":
            return jnp.sign(g), state
        d = g / weights
        return d / jnp.maximum(jnp.sqrt(jnp.sum(g * d)), 1e-300), state

    return optax.GradientTransformation(lambda params: optax.EmptyState(), update)


def _optimizer(weights, norm, lr, steps):
    schedule = optax.cosine_decay_schedule(lr, max(steps, 1), alpha=0.1)
    return optax.chain(steepest_descent(weights, norm), optax.sgd(schedule, momentum=0.5))


def _loss(kind, x, args):
    if kind == "white_box":
        return _white_loss(x, *args)
    return _surrogate_loss(x, *args, kind)


@functools.partial(kernel, static_argnames=("kind", "norm", "lr", "steps"))
def _step(z, state, args, geometry, *, kind, norm, lr, steps):
    x0, normals, weights, scale = geometry
    opt = _optimizer(weights, norm, lr, steps)
    val, g = jax.value_and_grad(lambda z: _loss(kind, x0 + (scale * z)[:, None] * normals, args))(z)
    upd, state = opt.update(g, state, z)
    return _project(optax.apply_updates(z, upd), weights, norm), state, val


@functools.partial(kernel, static_argnames=("kind",))
def _value(z, args, geometry, *, kind):
    x0, normals, _, scale = geometry
    return _loss(kind, x0 + (scale * z)[:, None] * normals, args)


def _run(setup, kind, loss_args, budget, norm, steps, lr, seed, z0, desc, bar):
    """Projected normalized gradient descent on z (x = x_m + budget * diag * z * n),
    step ``lr`` (in units of the budget) decaying to lr / 10; returns (z, positions,
    final loss, history). The jitted step is shared by every call with the same
    kind, norm, lr and steps (the budget is an argument)."""
    if norm not in ("mrms", "hausdorff"):
        raise ValueError(f"norm must be 'mrms' or 'hausdorff', not {norm!r}")
    x0 = jnp.asarray(setup.x)
    normals = jnp.asarray(setup.normals)
    weights = jnp.asarray(setup.areas / setup.areas.sum())
    geometry = (x0, normals, weights, jnp.asarray(budget * setup.diag))
    lr, steps = float(lr), int(steps)
    if z0 is None:
        z0 = 1e-3 * jax.random.normal(jax.random.key(seed), (len(setup.x),))
    z = _project(jnp.asarray(z0), weights, norm)
    state = _optimizer(weights, norm, lr, steps).init(z)
    hist = []
    pb = progress(steps, desc, bar)
    for _ in range(steps):
        z, state, val = _step(z, state, loss_args, geometry, kind=kind, norm=norm, lr=lr,
                              steps=steps)  # fmt: skip
        hist.append(float(val))
        pb.set_postfix_str(f"{hist[-1]:.4f}")
        pb.update()
    pb.close()
    final = float(_value(z, loss_args, geometry, kind=kind))
    positions = x0 + (geometry[3] * z)[:, None] * normals
    return z, np.asarray(positions), final, hist


def _white_loss(x, da, w, c, t_min, bands, pfa):
    coeffs = da.coeffs(x)
    return detection_value(coeffs, w, c, t_min, bands[0], bands[1], pfa).margin


def _finish(setup, mode, norm, budget, x_new, z, final, hist, key, params, measure):
    attacked = setup.mesh_with(x_new)
    det = detect(attacked, key, params) if key is not None else None
    h = budget * setup.diag * np.asarray(z)
    real = None
    if measure:
        real = float(metro_mrms(setup.mesh.vertices, setup.mesh.faces, attacked.vertices,
                                attacked.faces, n_samples=measure))  # fmt: skip
    return AdversarialResult(mode, norm, float(budget), attacked, setup.proxy(h), final, det,
                             real, hist, np.asarray(z))  # fmt: skip


def white_box(
    mesh: Mesh,
    key,
    params: Params | None = None,
    *,
    budget: float,
    norm: str = "mrms",
    steps: int = 60,
    learning_rate: float = 0.2,
    seed: int = 0,
    measure: int = 50_000,
    progress_bar: bool = True,
    _setup: _Setup | None = None,
    _z0=None,
) -> AdversarialResult:
    """Drive D_L of ``key`` under its threshold within ``budget`` (see module docstring).

    ``measure``: Metro samples for the real MRMS (0: skip).
    """
    params = Params() if params is None else params
    setup = _setup or _Setup(mesh, params)
    streams = _streams(key)
    a = setup.analyzer.analyze(setup.x, streams, require_all=False)
    da = DiffAnalysis.build(setup.analyzer, a)
    w = jnp.asarray(_embedder.watermarks(streams, params)[a.patch_ids])
    c = jnp.asarray(_embedder.strengths(params))
    args = (da, w, c, params.t_min, _Bands(params.n_low, params.n_high), params.pfa)
    z, x_new, final, hist = _run(
        setup, "white_box", args, budget, norm, steps, learning_rate, seed, _z0,
        "white-box attack", progress_bar,
    )  # fmt: skip
    return _finish(setup, "white_box", norm, budget, x_new, z, final, hist, streams, params,
                   measure)  # fmt: skip


@jax.tree_util.register_static
class _Bands(tuple):
    """(N_L, N_H) as a static pytree leaf."""

    def __new__(cls, n_low, n_high):
        return super().__new__(cls, (int(n_low), int(n_high)))


def _tri(rho):
    return jnp.abs(rho - 2.0 * jnp.round(0.5 * rho))


def _surrogate_loss(x, da, u_ref, sel, cw, kind):
    u = da.coeffs(x)
    rho = (u - u_ref) / cw
    if kind == "energy":
        return -jnp.sum(jnp.where(sel, jnp.minimum(rho * rho, 1.0), 0.0)) / jnp.sum(sel)
    a = jnp.abs(u)
    return 1.0 - jnp.sum(jnp.where(sel, a * _tri(rho), 0.0)) / jnp.sum(jnp.where(sel, a, 0.0))


def no_key(
    mesh: Mesh,
    params: Params | None = None,
    *,
    budget: float,
    norm: str = "mrms",
    n_keys: int = 8,
    surrogate: str = "expected_ratio",
    steps: int = 60,
    learning_rate: float = 0.2,
    seed: int = 0,
    check_key=None,
    measure: int = 50_000,
    progress_bar: bool = True,
    _setup: _Setup | None = None,
    _surrogate=None,
    _z0=None,
):
    """Attack without the key, on ``n_keys`` random layouts (see module docstring).

    ``check_key``: the true key, used only to report the real detector's verdict.
    """
    params = Params() if params is None else params
    if surrogate not in ("expected_ratio", "energy"):
        raise ValueError(f"surrogate must be 'expected_ratio' or 'energy', not {surrogate!r}")
    setup = _setup or _Setup(mesh, params)
    if _surrogate is None:
        _surrogate = surrogate_layouts(setup, params, n_keys, seed)
    da, u_ref, sel, cw = _surrogate
    z, x_new, final, hist = _run(
        setup, surrogate, (da, u_ref, sel, cw), budget, norm, steps, learning_rate, seed, _z0,
        "no-key attack", progress_bar,
    )  # fmt: skip
    streams = None if check_key is None else _streams(check_key)
    return _finish(setup, f"no_key/{surrogate}", norm, budget, x_new, z, final, hist, streams,
                   params, measure)  # fmt: skip


def surrogate_layouts(setup, params, n_keys, seed):
    """The attacker's random layouts: DiffAnalysis of all their patches, u_ref, the
    low-band selection and c |u_ref| (the cell half-width)."""
    pr = setup.analyzer.prepare(setup.x)
    analyses = []
    for i in range(n_keys):
        st = key_streams(f"jaxmark-surrogate-{seed}-{i}")
        try:
            analyses.append(setup.analyzer.analyze(setup.x, st, require_all=False, prepared=pr))
        except ValueError:
            continue
    da = DiffAnalysis.build(setup.analyzer, analyses)
    u_ref = np.concatenate([a.coeffs for a in analyses])
    low, _ = band_masks(params.n_high, params.n_low, params.n_high)
    c = _embedder.strengths(params)
    sel = low[None, :] & (np.abs(u_ref) >= params.t_min)
    cw = np.where(sel, c * np.abs(u_ref), 1.0)
    return da, jnp.asarray(u_ref), jnp.asarray(sel), jnp.asarray(cw)


# ---------------------------------------------------------------------------
# Thresholds
# ---------------------------------------------------------------------------


def minimal_budget(attack, lo: float, hi: float, rounds: int = 5, progress_bar: bool = False):
    """Smallest budget in [lo, hi] (geometric bisection) at which ``attack(budget, z0)``
    (an AdversarialResult) defeats the real detector; z0 is the warm start (the last
    defeating perturbation). Returns (best result or None, trace of (budget, d_low,
    defeated, mrms))."""
    trace = []
    res = attack(hi, None)
    trace.append((hi, res.detection.d_low, res.defeated, res.mrms))
    if not res.defeated:
        return None, trace
    best = res
    for _ in range(rounds):
        mid = math.sqrt(lo * hi)
        res = attack(mid, best.z)
        trace.append((mid, res.detection.d_low, res.defeated, res.mrms))
        if res.defeated:
            hi, best = mid, res
        else:
            lo = mid
    return best, trace


def noise_threshold(mesh, key, params, *, lo=0.01, hi=2.0, rounds=6, seed=0, measure=50_000):
    """Smallest noise percent (paper noise, geometric bisection) that defeats the detector,
    with its real MRMS. Returns dict(percent, mrms, d_low, trace)."""
    v, f = np.asarray(mesh.vertices), np.asarray(mesh.faces)

    def run(p):
        va, _ = ATTACKS["uniform_noise"](v, f, percent=p, seed=seed)
        return detect(mesh.with_vertices(va), key, params), va

    det, va = run(hi)
    trace = [(hi, det.d_low, not det.watermarked)]
    if det.watermarked:
        return {"percent": None, "mrms": None, "trace": trace}
    best = (hi, det, va)
    for _ in range(rounds):
        mid = math.sqrt(lo * hi)
        det, va = run(mid)
        trace.append((mid, det.d_low, not det.watermarked))
        if det.watermarked:
            lo = mid
        else:
            hi, best = mid, (mid, det, va)
    p, det, va = best
    m = float(metro_mrms(v, f, va, f, n_samples=measure))
    return {"percent": p, "mrms": m, "d_low": det.d_low, "trace": trace}


def taubin_threshold(mesh, key, params, *, iterations=(1, 2, 3, 5, 8, 12, 20, 30),
                     measure=50_000):  # fmt: skip
    """Fewest Taubin iterations (lambda 0.6, k_PB 0.1) that defeat the detector, with the
    real MRMS. Returns dict(iterations, mrms, d_low, trace)."""
    v, f = np.asarray(mesh.vertices), np.asarray(mesh.faces)
    trace = []
    for it in iterations:
        va, _ = ATTACKS["taubin_smoothing"](v, f, iterations=it)
        det = detect(mesh.with_vertices(va), key, params)
        m = float(metro_mrms(v, f, va, f, n_samples=measure))
        trace.append((it, det.d_low, not det.watermarked, m))
        if not det.watermarked:
            return {"iterations": it, "mrms": m, "d_low": det.d_low, "trace": trace}
    return {"iterations": None, "mrms": None, "trace": trace}


def _at_mrms(mesh, key, params, target, measure):
    """Noise and one-step Laplacian smoothing scaled to the MRMS ``target``: their D_L."""
    v, f = np.asarray(mesh.vertices), np.asarray(mesh.faces)
    out = {}
    for name, fn, knob, start in (
        ("noise", lambda k: ATTACKS["uniform_noise"](v, f, percent=k, seed=0)[0], "percent", 0.1),
        ("smoothing", lambda k: ATTACKS["laplacian_smoothing"](v, f, iterations=1, lambda_=k,
                                                               keep_boundary=False)[0],
         "lambda", 0.1),
    ):  # fmt: skip
        m1 = float(metro_mrms(v, f, fn(start), f, n_samples=measure))
        k = start * target / m1  # both scale linearly with their knob at small sizes
        va = fn(k)
        det = detect(mesh.with_vertices(va), key, params)
        out[name] = {knob: k, "mrms": float(metro_mrms(v, f, va, f, n_samples=measure)),
                     "d_low": det.d_low, "defeated": not det.watermarked}  # fmt: skip
    return out


def compare(
    mesh: Mesh,
    key,
    params: Params | None = None,
    *,
    hi: float = 2e-4,
    lo: float = 2e-7,
    rounds: int = 5,
    steps: int = 40,
    n_keys: int = 8,
    surrogate: str = "expected_ratio",
    measure: int = 50_000,
    progress_bar: bool = False,
) -> dict:
    """MRMS at which each attack defeats the detector on the marked ``mesh``: white box,
    no key, paper noise, Taubin; and noise / smoothing scaled to the adversaries' MRMS."""
    params = Params() if params is None else params
    setup = _Setup(mesh, params)
    streams = _streams(key)
    surr = surrogate_layouts(setup, params, n_keys, 0)
    out = {}
    runs = {
        "white_box": lambda b, z0: white_box(mesh, streams, params, budget=b, steps=steps,
                                             measure=measure, progress_bar=progress_bar,
                                             _setup=setup, _z0=z0),
        "no_key": lambda b, z0: no_key(mesh, params, budget=b, steps=steps, check_key=streams,
                                       surrogate=surrogate, measure=measure,
                                       progress_bar=progress_bar, _setup=setup, _surrogate=surr,
                                       _z0=z0),
    }  # fmt: skip
    for name, run in runs.items():
        best, trace = minimal_budget(run, lo, hi, rounds)
        out[name] = {
            "budget": None if best is None else best.budget,
            "mrms": None if best is None else best.mrms,
            "d_low": None if best is None else best.detection.d_low,
            "trace": trace,
        }
        if best is not None:
            out[name]["same_mrms"] = _at_mrms(mesh, streams, params, best.mrms, measure)
    out["noise"] = noise_threshold(mesh, streams, params, measure=measure)
    out["taubin"] = taubin_threshold(mesh, streams, params, measure=measure)
    return out
