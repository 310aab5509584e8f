"""The closed-loop embedder (Section IV.D, made to agree with blind detection).

The paper embeds in one shot: quantize the coefficients (eq. 49), synthesize
the differences (eq. 51) and move the vertices along u (eqs 52-53). Blind
re-analysis of the result then misses the lattice, because the watermark
itself moves the smoothed copy, the normalization and the charts. Here
embedding solves for the mesh whose blind analysis lands on the targets:

* targets: the lattice points of eq. 49, fixed once from the analysis of the
  original mesh (coefficients below t_min keep their value). A patch is a candidate
  at a scale (:class:`PatchRegistry`): where an iterate's blind layout places a
  candidate at another scale (the watermark moved one of its decisions across its
  threshold), that patch takes its own targets from its first coefficients. Keyed
  by the candidate alone, its targets were another patch's: the fandisk at c = 0.02
  (bench key 0, a fold share 0.00998 against 0.01) oscillated for 12 iterations
  (D_L 0.958); now 3 (D_L 1.0);
* step: with the current analysis (charts frozen), coefficients are exactly
  linear in the vertices' u, c = B u; the step is the minimum-norm change of u
  (in the vertex-area metric) that hits every target of every patch at once,
  du = M^-1 B^T (B M^-1 B^T)^-1 (t - c). Overlapping patches are thus
  handled exactly, by one joint solve, rather than in the paper's order.
  Vertices move along their spheroidal height only (eq. 53), so the ratio of
  du to the synthesized difference is a smooth weight; displacement fades to
  zero at the patch border with the analysis taper;
* loop: re-analyse (new smoothing, frame, geodesics, charts) and repeat,
  with Anderson acceleration of the fixed-point map, until the blind detector
  itself reports D_L and D_H above ``params.target_ratio``. The step keeps B
  and its factorized Gram matrix from the first analysis (a chord method:
  B is rebuilt only when the iterate places other patches, candidates or radii,
  or the last step lost ground), so that an iteration costs one blind analysis
  and no more. With the surface analysis the maps also run through the patch
  frames, and extra rows keep the volume moments (the frame's data) fixed;
* degrees of freedom: a patch whose vertices cannot move all its coefficients
  independently (a coarse patch: fewer well-spread vertices than coefficients)
  aims only at its rows of degree <= N, N the highest degree at which they
  can (:func:`aimed_rows`); its higher rows keep whatever value they take, and
  the loop's stopping test counts them as met. The detector is unchanged: such
  a patch simply votes less in D_H;
* bounds: a step that would move some vertex by more than half the distortion
  budget (``displacement_budget``) becomes a Levenberg-Marquardt step that does
  not, so no patch ever gets a singular step. The iterate returned is the best
  one seen within the budget; when it is not detected at ``params.pfa``,
  :class:`EmbeddingError` is raised instead of returning it.
"""

from __future__ import annotations

from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np
import scipy.linalg as sla

from jaxmark.mesh.geometry import vertex_areas
from jaxmark.scheme.companding import detector_coefficients, embed_rule, weight_cap
from jaxmark.scheme.detection_ratio import detection_ratio
from jaxmark.scheme.keys import watermark_sequence
from jaxmark.scheme.tail import h0_v_moments
from jaxmark.spheroidal.coordinates import jacobi_to_cartesian
from jaxmark.spheroidal.legendre import degrees_orders


@runtime_checkable
class LoopAnalyzer(Protocol):
    """What the closed loop needs of an analysis (the smoothed
    :class:`~jaxmark.scheme.analysis.Analyzer` and the
    :class:`~jaxmark.scheme.surface.SurfaceAnalyzer` both provide it): its
    parameters, analysed rows, component and faces; the blind analysis; each patch's
    derivative map; the rows the step keeps fixed (or None); the direction each
    vertex moves along (or None: the paper's d x / d u)."""

    params: object
    rows: np.ndarray
    vertices: np.ndarray
    faces: np.ndarray

    def analyze(self, x, streams, require_all=True, prepared=None, with_maps=True): ...

    def with_maps(self, a): ...

    def frame_constraints(self, a) -> np.ndarray | None: ...

    def step_directions(self, a) -> np.ndarray | None: ...


class EmbeddingError(ValueError):
    """The closed loop could not produce a mesh that its own detector finds within
    the distortion budget; nothing is returned."""


DISPLACEMENT_BUDGET = 5.0

COND_MAX = 10.0
"""The largest condition number of a patch's map (in the vertex-area metric) over
the rows it aims at: rows beyond it are left to the lattice's own tolerance rather
than bought with a near-singular step (coarse patches are rank-deficient from
degree 8 on). The measurements behind 10: ``docs/measurements.md``."""


def displacement_budget(params, radius: float) -> float:
    """The largest move of any vertex an embedding may make, in normalized units:
    ``DISPLACEMENT_BUDGET`` times c times the largest patch radius (a lattice step
    of a patch-sized height; embeddings measured so far move vertices by at most
    about a third of it)."""
    return DISPLACEMENT_BUDGET * float(np.max(strengths(params))) * radius


class EmbedTrace(NamedTuple):
    """Per iteration: D_L, D_H, the largest relative target residual, RMS step, and
    the patches the blind analysis placed (K, or fewer where the layout runs out of
    candidates, down to ``Params.patches_needed``)."""

    d_low: list
    d_high: list
    max_rel_residual: list
    rms_step: list
    n_patches: list


def strengths(params) -> np.ndarray:
    """c_nm for every flat coefficient index ((N_H+1)^2,)."""
    n, _ = degrees_orders(params.n_high)
    if params.strengths_by_degree is not None:
        return np.asarray(params.strengths_by_degree, dtype=np.float64)[n]
    return np.where(n <= params.n_low, params.strength, params.c_high)


def watermarks(streams, params) -> np.ndarray:
    """The key's watermark sequences, one row per candidate patch."""
    return np.asarray(watermark_sequence(streams, params.n_candidates, params.n_high))


def h0_mean(params) -> float:
    """The H0 mean of D_L: E[v] for x uniform within its (asymmetric) cell, 1/2 + ~c/2
    (the paper's Appendix C rounds it to 1/2, which understates Pfa in the far tail)."""
    return float(h0_v_moments(params.strength)[0])


def ratios(coeffs, w, params):
    """The detector's statistics for coefficients (K, n_coef) and watermarks (K, n_coef)
    (companded first where ``params`` has a lattice floor or ceiling)."""
    return detection_ratio(
        detector_coefficients(coeffs, params), w, strengths(params), params.t_min,
        params.n_low, params.n_high, mean=h0_mean(params), weight_cap=weight_cap(params),
    )  # fmt: skip


def aimed_rows(
    block: np.ndarray, degrees: np.ndarray, n_low: int, high_band: bool = True
) -> np.ndarray:
    """The rows (a mask over ``degrees``) that a patch's step aims at, from the
    patch's Gram block B M^-1 B^T over all its rows: those of degree <= N, N the
    highest degree whose rows have a map of condition at most ``COND_MAX`` (so
    that its vertices can move them independently), and never fewer than the
    low band's (D_L, the detection statistic, must be reachable). Without
    ``high_band`` (``Params.high_band``) N is the low band's top degree."""
    if not high_band:
        return degrees <= n_low
    for top in np.unique(degrees)[::-1]:
        if top <= n_low:
            break
        sel = degrees <= top
        ev = np.linalg.eigvalsh(block[np.ix_(sel, sel)])
        if ev[0] > 0 and ev[-1] <= COND_MAX**2 * ev[0]:
            return sel
    return degrees <= n_low


SAME_PATCH = 0.05
"""Two patches of one candidate are the same patch when their radii differ by less than
this share: the layouts' scales are 15% or more apart, while the smoothed analysis'
radius unit (its surface area) moves by about 1e-4 from one iterate to the next."""


class PatchRegistry:
    """The patches the closed loop has met, a patch being a candidate at a scale:
    :meth:`identities` gives each patch of an analysis a stable (candidate, n) key."""

    def __init__(self):
        self._radii: dict[int, list[float]] = {}

    def identities(self, a) -> list:
        out = []
        for j, r in zip(a.patch_ids, a.radii, strict=True):
            seen = self._radii.setdefault(int(j), [])
            n = next((n for n, r0 in enumerate(seen) if abs(r - r0) < SAME_PATCH * r0), None)
            if n is None:
                seen.append(float(r))
                n = len(seen) - 1
            out.append((int(j), n))
        return out


def closed_loop(analyzer: LoopAnalyzer, x0: np.ndarray, streams, verbose=None):
    """Embed into positions x0 (n, 3) of ``analyzer``'s vertices; returns (x, trace)."""
    p = analyzer.params
    rows = analyzer.rows
    w_all = watermarks(streams, p)
    a = analyzer.analyze(x0, streams)
    mass = vertex_areas(a.frame.apply(x0), analyzer.faces)
    # Keyed by patch, a candidate at a scale (PatchRegistry; the module docstring).
    targets: dict[tuple, np.ndarray] = {}
    aims: dict[tuple, np.ndarray] = {}  # patch -> rows its step aims at
    degrees = degrees_orders(p.n_high)[0][rows]
    cvec = strengths(p)

    def target_for(ident, coeffs):
        if ident not in targets:
            w = w_all[ident[0]]
            t, moved = (np.asarray(v) for v in embed_rule(coeffs, w, cvec, p))
            targets[ident] = np.where(moved, t, coeffs)
        return targets[ident]

    trace = EmbedTrace([], [], [], [], [])
    x = x0.copy()
    best = (-np.inf, x0, None)
    budget = displacement_budget(p, float(np.max(a.radii)))
    step_cap = 0.5 * budget
    hist_x, hist_g = [], []
    solver, solver_idents = None, None
    registry = PatchRegistry()
    last_score = -np.inf
    for it in range(p.max_iterations + 1):
        if it > 0:
            # Coefficients only: the step reuses B (and its factorized Gram matrix)
            # from the last analysis that placed the same patches (a chord
            # Gauss-Newton step; B moves little from one iterate to the next).
            a = analyzer.analyze(x, streams, with_maps=False)
        stats = ratios(a.coeffs, w_all[a.patch_ids], p)
        idents = registry.identities(a)
        resid = np.stack(
            [target_for(i, a.coeffs[k])[rows] - a.coeffs[k, rows] for k, i in enumerate(idents)]
        )
        aim = np.stack([aims.get(i, np.ones(len(rows), bool)) for i in idents])
        # The stopping test counts the rows a patch does not aim at as met.
        met = stats
        if not aim.all():
            on_target = a.coeffs.copy()
            on_target[:, rows] += resid * ~aim
            met = ratios(on_target, w_all[a.patch_ids], p)
        score = min(float(met.d_low), float(np.nan_to_num(met.d_high, nan=1.0)))
        if p.compensation < 1.0:
            # The targets themselves sit (1 - alpha) of a cell from their lattice
            # points: the score is the statistics' shortfall from the targets' own.
            on_target = a.coeffs.copy()
            on_target[:, rows] += resid
            ideal = ratios(on_target, w_all[a.patch_ids], p)
            score = 1.0 - max(
                float(ideal.d_low) - float(met.d_low),
                float(np.nan_to_num(ideal.d_high - met.d_high, nan=0.0)),
            )
        resid = resid * aim
        tmag = np.stack([np.abs(targets[i][rows]) for i in idents])
        big = (tmag >= p.t_min) & aim
        rel = float(np.max(np.abs(resid[big]) / tmag[big])) if big.any() else 0.0
        trace.d_low.append(float(stats.d_low))
        trace.d_high.append(float(stats.d_high))
        trace.max_rel_residual.append(rel)
        trace.n_patches.append(len(a.patch_ids))
        if verbose:
            verbose(
                f"iter {it}: D_L={stats.d_low:.5f} D_H={stats.d_high:.5f} "
                f"max rel residual {rel:.2e}"
            )
        moved = float(np.max(np.linalg.norm(x - x0, axis=1))) * a.frame.scale
        if score > best[0] and moved <= budget:
            best = (score, x.copy(), stats)
        if score >= p.target_ratio or it == p.max_iterations:
            trace.rms_step.append(0.0)
            break
        # B is rebuilt when the patches differ from the solver's, and when the last
        # step lost ground (the chord has drifted too far from this iterate).
        stale = solver is not None and len(trace.d_low) > 1 and score < last_score
        if solver is None or stale or solver_idents != idents:
            a = analyzer.with_maps(a)
            solver = GramSolver(a, mass, len(rows), analyzer.frame_constraints(a))
            solver_idents = idents
            # Each patch's aim is decided once, from the first maps that place it
            # (the solver leaves the other rows' residuals out of the step).
            for k, i in enumerate(idents):
                if i not in aims:
                    aims[i] = aimed_rows(solver.block(k), degrees, p.n_low, p.high_band)
            solver.aim(np.stack([aims[i] for i in idents]))
        last_score = score
        g, du = solver.step(a, resid, p.eps, x, step_cap, analyzer.step_directions(a))
        trace.rms_step.append(float(np.sqrt(np.mean(du**2))))
        # Anderson acceleration (type II) of the fixed-point map x -> x + g(x).
        hist_x.append(x.copy())
        hist_g.append(g.copy())
        hist_x, hist_g = hist_x[-(p.anderson_memory + 1) :], hist_g[-(p.anderson_memory + 1) :]
        if len(hist_x) > 1 and p.anderson_memory > 0:
            dx = np.stack([(hist_x[i + 1] - hist_x[i]).ravel() for i in range(len(hist_x) - 1)], 1)
            dg = np.stack([(hist_g[i + 1] - hist_g[i]).ravel() for i in range(len(hist_g) - 1)], 1)
            gamma = np.linalg.lstsq(dg, g.ravel(), rcond=None)[0]
            x = x + g - ((dx + dg) @ gamma).reshape(x.shape)
        else:
            x = x + g
    if best[2] is None or not float(best[2].log10_pfa_low) <= np.log10(p.pfa):
        got = (
            "no iterate within the distortion budget"
            if best[2] is None
            else (f"D_L={float(best[2].d_low):.4f} (log10 Pfa {float(best[2].log10_pfa_low):.1f})")
        )
        raise EmbeddingError(
            f"embedding did not converge: after {len(trace.d_low) - 1} iterations the best "
            f"mesh gives {got}, not detected at Pfa {p.pfa:g}; try a larger strength "
            "(--strength), fewer patches (--patches) or a lower n_high (--n-high)"
        )
    return best[1], trace


def _gram_block(terms_k, terms_l, mass, same=False):
    """B_k M^-1 B_l^T from two maps' terms (:meth:`PatchMap.terms`), each pair of terms
    over the columns they share; None where they share none. ``same``: the diagonal
    block (k = l), whose dense term needs no intersection."""
    out = None
    for i, (ck, lk, rk) in enumerate(terms_k):
        for j, (cl, ll, rl) in enumerate(terms_l):
            if same and i == j:
                core = (rk * (1.0 / mass[ck])) @ rk.T
            else:
                shared, ik, il = np.intersect1d(ck, cl, assume_unique=True, return_indices=True)
                if len(shared) == 0:
                    continue
                core = (rk[:, ik] / mass[shared]) @ rl[:, il].T
            if lk is not None:
                core = lk @ core
            if ll is not None:
                core = core @ ll.T
            out = core if out is None else out + core
    return out


class GramSolver:
    """The minimum-norm change of u (in the vertex-area metric ``mass``) that moves
    every patch's coefficients by a given residual, with the patches' maps B of
    one analysis: du = M^-1 B^T (B M^-1 B^T)^-1 r, the Gram matrix factorized once.

    The Gram matrix B M^-1 B^T is assembled block by block: block (k, l) only
    involves the vertices that patches k and l share, so patches that do not
    overlap contribute zero blocks and the cost is that of the K diagonal
    blocks rather than of one dense (K r) x n product.
    """

    def __init__(self, a, mass, n_rows, constraints=None):
        maps = a.maps
        self.maps = maps
        self.n_rows = n_rows
        # Each map as terms (columns, left, right), B = sum left @ right: one dense
        # term, or a patch's own part and its frame's low-rank part (FramedMap).
        self.terms = [m.terms() for m in maps]
        self.mass = mass
        k_n = len(maps)
        gram = np.zeros((k_n * n_rows, k_n * n_rows))
        for k in range(k_n):
            blk = slice(k * n_rows, (k + 1) * n_rows)
            gram[blk, blk] = _gram_block(self.terms[k], self.terms[k], mass, same=True)
            for l in range(k + 1, k_n):
                off = _gram_block(self.terms[k], self.terms[l], mass)
                if off is None:
                    continue
                bll = slice(l * n_rows, (l + 1) * n_rows)
                gram[blk, bll] = off
                gram[bll, blk] = off.T
        self.columns = np.unique(np.concatenate([m.columns for m in maps]))
        # Optional rows that the step must leave unchanged (the moments the frame
        # is computed from), over the patches' vertices only: [B; C] du = [r; 0].
        self.cons = None
        if constraints is not None:
            cc = constraints[:, self.columns]
            cc = cc / np.maximum(np.linalg.norm(cc, axis=1, keepdims=True), 1e-300)
            self.cons = cc
            q = len(cc)
            big = np.zeros((k_n * n_rows + q, k_n * n_rows + q))
            big[: k_n * n_rows, : k_n * n_rows] = gram
            minv_c = 1.0 / mass[self.columns]
            for k, terms in enumerate(self.terms):
                blk = slice(k * n_rows, (k + 1) * n_rows)
                off = 0.0
                for cols, left, right in terms:
                    pos = np.searchsorted(self.columns, cols)
                    part = (right * (1.0 / mass[cols])) @ cc[:, pos].T
                    off = off + (part if left is None else left @ part)
                big[blk, k_n * n_rows :] = off
                big[k_n * n_rows :, blk] = off.T
            big[k_n * n_rows :, k_n * n_rows :] = (cc * minv_c) @ cc.T
            self.minv_c = minv_c
            gram = big
        self.gram = gram
        self.scale = np.trace(gram) / len(gram)
        self.lam = 1e-14
        self.aimed = None
        self.factor = self._factor(self.lam)

    def block(self, k):
        """Patch k's diagonal Gram block B_k M^-1 B_k^T."""
        blk = slice(k * self.n_rows, (k + 1) * self.n_rows)
        return self.gram[blk, blk]

    def aim(self, aimed):
        """Aim the steps at the rows ``aimed`` (K, n_rows) only: the others leave the
        system (their Gram rows become those of a unit equation with zero right-hand
        side, so that they take no part in du). All True changes nothing."""
        aimed = np.asarray(aimed, bool)
        if aimed.all():
            return
        off = np.flatnonzero(~aimed.ravel())
        self.gram = self.gram.copy()
        self.gram[off, :] = 0.0
        self.gram[:, off] = 0.0
        self.gram[off, off] = self.scale
        self.aimed = aimed
        self.factor = self._factor(self.lam)

    def _factor(self, lam):
        g = self.gram.copy()
        g[np.diag_indices_from(g)] += lam * self.scale
        return sla.cho_factor(g)

    def du(self, resid, n, cap=np.inf):
        """du (n,) for a residual (K, n_rows): the minimum-norm step, or, where that
        moves some vertex by more than ``cap``, the Levenberg-Marquardt step
        M^-1 B^T (B M^-1 B^T + lam I)^-1 r with the smallest lam (by factors of 10)
        that keeps within it: a patch with fewer degrees of freedom than
        coefficients gets a bounded step, never a singular one."""
        lam = self.lam
        du = self._solve(resid, n, self.factor)
        while float(np.max(np.abs(du))) > cap and lam < 1e6:
            lam = max(lam * 10.0, 1e-8)
            du = self._solve(resid, n, self._factor(lam))
        return du

    def _solve(self, resid, n, factor):
        rhs = resid.ravel() if self.aimed is None else (resid * self.aimed).ravel()
        if self.cons is not None:
            rhs = np.concatenate([rhs, np.zeros(len(self.cons))])
        y = sla.cho_solve(factor, rhs)
        du = np.zeros(n)
        r = self.n_rows
        for k, terms in enumerate(self.terms):
            yk = y[k * r : (k + 1) * r]
            for cols, left, right in terms:
                yt = yk if left is None else left.T @ yk
                du[cols] += (1.0 / self.mass[cols]) * (right.T @ yt)
        if self.cons is not None:
            du[self.columns] += self.minv_c * (self.cons.T @ y[len(self.maps) * r :])
        return du

    def step(self, a, resid, eps, x, cap=np.inf, directions=None):
        """The displacement (n, 3) of positions x along the spheroidal height of
        analysis ``a`` (its frame and coordinates), or along ``directions`` (n, 3),
        unit vectors in the normalized frame, where the analysis gives them; and
        du on the moved vertices; no vertex moves by more than ``cap`` (normalized
        units; see :meth:`du`)."""
        du_full = self.du(resid, len(x), cap)
        peak = float(np.max(np.abs(du_full)))
        if peak > cap:
            du_full *= cap / peak
        cols = self.columns
        lam, phi, u = a.jacobi
        # The whole array goes through the transform (a fixed shape: no new
        # compilation per iterate); only the patches' vertices take the result.
        if directions is None:
            moved = a.frame.invert(np.asarray(jacobi_to_cartesian(lam, phi, u + du_full, eps)))
        else:
            moved = a.frame.invert(a.normalized + du_full[:, None] * directions)
        g = np.zeros_like(x)
        g[cols] = moved[cols] - x[cols]
        return g, du_full[cols]
