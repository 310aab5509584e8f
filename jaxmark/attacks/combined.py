"""Attack chains, and the paper's (Tables I and III) and the LIRIS benchmark's attack
sets as presets (gathered in :mod:`jaxmark.attacks.presets`).

A preset maps a name to ``(function, params)``; run it as
``function(vertices, faces, **params, seed=seed)``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from ._mesh import as_arrays

__all__ = ["compose", "liris_attacks", "paper_attacks", "step_seeds", "table3_attacks"]


def step_seeds(seed: int, n: int) -> list[int]:
    """``n`` independent integer seeds derived from ``seed`` (``numpy.random.SeedSequence``)."""
    return [int(s.generate_state(1)[0]) for s in np.random.SeedSequence(seed).spawn(n)]


def _resolve(attack) -> Callable:
    if callable(attack):
        return attack
    from . import ATTACKS

    try:
        return ATTACKS[attack]
    except KeyError:
        raise KeyError(f"unknown attack {attack!r}; known: {sorted(ATTACKS)}") from None


def compose(
    vertices,
    faces,
    *,
    steps: Sequence[tuple[str | Callable, dict]] = (),
    then_similarity: bool = False,
    similarity_params: dict | None = None,
    seed: int,
):
    """Apply the attacks of ``steps`` in order, then optionally a random similarity.

    Paper, Section V: "it is implied that similarity transformations are combined with
    any of the aforementioned attacks": ``then_similarity=True`` ends the chain with
    :func:`~jaxmark.attacks.similarity.random_similarity` (``similarity_params`` passed
    to it). Table I's J is ``H + B`` (simplification 0.2, then noise 0.3 %) and K is
    ``H + E`` (simplification 0.2, then Taubin 2 iterations).

    Parameters
    ----------
    vertices : (n, 3) float array; faces : (m, 3) int array.
    steps : sequence of ``(attack, params)``, ``attack`` a callable or a name in
        :data:`jaxmark.attacks.ATTACKS`, ``params`` its keyword arguments (no seed).
    then_similarity : end with a random similarity transform.
    similarity_params : keyword arguments of ``random_similarity``.
    seed : master seed; step ``i`` gets the ``i``-th seed of :func:`step_seeds`, the
        final similarity the last one.

    Returns ``(vertices (k, 3), faces (m', 3))``.
    """
    from .similarity import random_similarity

    v, f = as_arrays(vertices, faces)
    seeds = step_seeds(seed, len(steps) + 1)
    for (attack, params), s in zip(steps, seeds, strict=False):
        v, f = _resolve(attack)(v, f, **dict(params), seed=s)
    if then_similarity:
        v, f = random_similarity(v, f, **(similarity_params or {}), seed=seeds[-1])
    return v, f


def paper_attacks(similarity: bool = True) -> dict[str, tuple[Callable, dict]]:
    """Table I of Konstantinides et al. (2009): attacks A-K.

    With ``similarity`` (the paper's protocol) every attack is followed by a random
    similarity transform; A is then the similarity alone (without it, A is the
    identity).
    """
    base = {
        "A_similarity": [],
        "B_noise_0.3": [("uniform_noise", {"percent": 0.3})],
        "C_noise_0.7": [("uniform_noise", {"percent": 0.7})],
        "D_noise_0.9": [("uniform_noise", {"percent": 0.9})],
        "E_taubin_2": [("taubin_smoothing", {"iterations": 2})],
        "F_taubin_5": [("taubin_smoothing", {"iterations": 5})],
        "G_taubin_12": [("taubin_smoothing", {"iterations": 12})],
        "H_simplification_0.2": [("simplification", {"reduction": 0.2, "count": "vertices"})],
        "I_simplification_0.6": [("simplification", {"reduction": 0.6, "count": "vertices"})],
    }
    base["J_H+B"] = base["H_simplification_0.2"] + base["B_noise_0.3"]
    base["K_H+E"] = base["H_simplification_0.2"] + base["E_taubin_2"]
    return {
        name: (compose, {"steps": tuple(steps), "then_similarity": similarity})
        for name, steps in base.items()
    }


def liris_attacks() -> dict[str, tuple[Callable, dict]]:
    """The LIRIS benchmark's attacks (Wang, Lavoue, Denis, Baskurt, He, SMI 2010)."""
    from .cropping import cropping
    from .noise import liris_noise
    from .quantization import quantization
    from .reordering import reordering
    from .similarity import liris_similarity
    from .simplification import simplification
    from .smoothing import laplacian_smoothing
    from .subdivision import loop_subdivision, midpoint_subdivision, sqrt3_subdivision

    presets: dict[str, tuple[Callable, dict]] = {"reordering": (reordering, {})}
    for a in (0.05, 0.1, 0.3, 0.5):
        presets[f"noise_{a}"] = (liris_noise, {"intensity": a})
    presets["similarity"] = (liris_similarity, {})
    for it in (5, 10, 30, 50):
        presets[f"smoothing_{it}"] = (laplacian_smoothing, {"iterations": it, "lambda_": 0.1})
    for bits in (11, 10, 9, 8, 7):
        presets[f"quantization_{bits}"] = (quantization, {"bits": bits})
    presets["subdivision_loop"] = (loop_subdivision, {"iterations": 1})
    presets["subdivision_sqrt3"] = (sqrt3_subdivision, {"iterations": 1})
    presets["subdivision_midpoint"] = (midpoint_subdivision, {"iterations": 1})
    for pct in (10, 30, 50, 70, 90, 95, 97.5):
        presets[f"simplification_{pct}"] = (
            simplification,
            {"reduction": pct / 100.0, "count": "edges"},
        )
    for pct in (10, 30, 50):
        presets[f"cropping_{pct}"] = (cropping, {"fraction": pct / 100.0})
    return presets


def table3_attacks() -> dict[str, tuple[Callable, dict]]:
    """The attacks of Table III of Konstantinides et al. (2009), its figures taken from
    Cho, Prost and Jung (2007): quadric simplification removing 30, 50, 70 % of the
    vertices and uniform noise of 0.1, 0.2, 0.3 %, with no similarity after them (the
    baselines are similarity invariant; the comparison is of the attacks alone)."""
    from .noise import uniform_noise
    from .simplification import simplification

    presets: dict[str, tuple[Callable, dict]] = {}
    for r in (0.3, 0.5, 0.7):
        presets[f"table3_simplification_{r}"] = (
            simplification,
            {"reduction": r, "count": "vertices"},
        )
    for pct in (0.1, 0.2, 0.3):
        presets[f"table3_noise_{pct}"] = (uniform_noise, {"percent": pct})
    return presets
