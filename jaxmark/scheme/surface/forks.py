"""Layout forks: a blind layout's marginal decisions tried the other way at detection.

The surface layout (:meth:`SurfaceAnalyzer._place`) tries the key's candidates in
order and accepts or rejects each at each scale by thresholds: the window coherence,
the incidence of the key line, the separation from the patches already accepted, the
fold share of the chart. An attack moves those values a little; where one crosses its
threshold, that candidate leaves or enters the layout, later ones may follow through
the separation test, and the changed patches vote at chance. On the horse under 0.3%
noise 3 of 5 Table I keys changed their layout this way, and one of them fell from
D_L 0.82 (the embedded layout, held) to 0.65 (``benchmarks/results/surface/forks/``).

A detection with ``Params(layout_forks=F)`` therefore records each decision's margin,
its distance from the threshold in units of the band :data:`BANDS` gives that test
(how far the attacks move it), takes the F decisions with margins below 1, nearest
first, and analyses the mesh again once for each with that one decision turned the
other way (the rest of the layout re-decided after it). It reports the layout with the
largest D_L and states its false-alarm probability times M, the number of distinct
layouts tried (the union bound: under H0 the max of M statistics exceeds d with
probability at most M P(D >= d); the forks are chosen from the surface alone, never
from the watermark). Embedding is unchanged: it makes its own layout's decisions.
"""

from __future__ import annotations

import math

import numpy as np

BANDS = {
    "coherence": 0.03,  # absolute: noise moves a window's coherence 0.003-0.006, Taubin 0.01-0.03
    "incidence": 0.03,  # absolute, on |cos| of the key line with the window normal
    "separation": 0.05,  # relative, on distance / (min_centre_separation (r + r'))
    "fold": 2.0,  # a factor on the fold share: noise 0.3% took the horse's 0.0033 to 0.0158
}
"""How far each test's value may move before its decision counts as settled: a decision
whose value lies within one band of its threshold is marginal (margin < 1)."""


def coherence_margin(value: float, threshold: float) -> float:
    return abs(value - threshold) / BANDS["coherence"] if math.isfinite(value) else math.inf


def incidence_margin(value: float, threshold: float) -> float:
    return abs(value - threshold) / BANDS["incidence"] if math.isfinite(value) else math.inf


def separation_margin(ratio: float) -> float:
    """Margin of the separation test from distance / (separation (r + r'))."""
    return abs(ratio - 1.0) / BANDS["separation"]


def fold_margin(fold: float, ratio: float) -> float:
    """Margin of the fold test: |log(fold / ratio)| / log(band); a chart with no
    reversed cell (fold 0) is settled."""
    if not fold > 0 or not math.isfinite(fold):
        return math.inf
    return abs(math.log(fold / ratio)) / math.log(BANDS["fold"])


def rejection_margin(reason: str, report, separation: float, params) -> float:
    """Margin of a candidate's rejection by ``reason`` (inf where no band covers it:
    no surface on the line, the boundary, an ambiguous line)."""
    from jaxmark.scheme.surface.layout import MIN_INCIDENCE

    if reason == "coherence" and report and "coherence" in report:
        return coherence_margin(report["coherence"], params.min_coherence)
    if reason == "grazing" and report and "incidence" in report:
        return incidence_margin(report["incidence"], MIN_INCIDENCE)
    if reason == "separation":
        return separation
    return math.inf


def acceptance_margin(report, separation: float, params) -> float:
    """Margin of an accepted candidate's window and separation tests (its fold test's
    margin is taken apart): the smallest of them."""
    from jaxmark.scheme.surface.layout import MIN_INCIDENCE

    m = separation
    if report and "coherence" in report:
        m = min(m, coherence_margin(report["coherence"], params.min_coherence))
        m = min(m, incidence_margin(report["incidence"], MIN_INCIDENCE))
    return m


def marginal(decisions, n_forks: int) -> list[tuple[int, int]]:
    """The (candidate, scale) pairs of the ``n_forks`` decisions with the smallest
    margins below 1, nearest first (ties in the order they were made)."""
    order = sorted((m, i) for i, (_, _, _, m) in enumerate(decisions) if m < 1.0)
    return [(decisions[i][0], decisions[i][1]) for _, i in order[:n_forks]]


def layout_signature(a) -> tuple:
    """What tells two layouts apart: the candidates and their radii."""
    return tuple(zip(a.patch_ids.tolist(), np.round(a.radii, 12).tolist(), strict=True))


def fork_analyses(analyzer, x, streams, params, prepared=None) -> list:
    """The detection analyses of positions x with the key's streams: the blind layout
    first, then one per marginal decision turned (:func:`marginal`), distinct layouts
    only. A fork that places no patch is left out."""
    from jaxmark.scheme.analysis import PatchError

    pr = analyzer.prepare(x) if prepared is None else prepared
    decisions: list = []
    cache: dict = {}  # windows and coefficients shared by the layouts
    first = analyzer.analyze(x, streams, require_all=False, prepared=pr, with_maps=False,
                             decisions=decisions, cache=cache)  # fmt: skip
    out, seen = [first], {layout_signature(first)}
    for jk in marginal(decisions, params.layout_forks):
        try:
            a = analyzer.analyze(x, streams, require_all=False, prepared=pr, with_maps=False,
                                 flips=frozenset([jk]), cache=cache)  # fmt: skip
        except PatchError:
            continue
        sig = layout_signature(a)
        if sig not in seen:
            seen.add(sig)
            out.append(a)
    return out


__all__ = [
    "BANDS",
    "acceptance_margin",
    "fold_margin",
    "fork_analyses",
    "layout_signature",
    "marginal",
    "rejection_margin",
    "separation_margin",
]
