"""jaxmark.attacks: the attacks of the paper's experiments and of the LIRIS benchmark.

Every attack is a pure function on plain arrays::

    new_vertices, new_faces = attack(vertices, faces, *, **params, seed=seed)

with ``vertices`` an ``(n, 3)`` float64 array and ``faces`` an ``(m, 3)`` int64 array;
random attacks draw from ``numpy.random.default_rng(seed)``, deterministic ones accept
and ignore ``seed``. Inputs are never modified; outputs are valid triangle meshes
(indices in range, no degenerate or duplicate faces; decimation output repaired to be
edge-manifold).

``ATTACKS`` maps names to the functions. The presets (:mod:`jaxmark.attacks.presets`)
map names to ``(function, params)``: ``PAPER_ATTACKS`` (Konstantinides et al., IEEE
TMM 2009, Table I, each followed by a random similarity), ``LIRIS_ATTACKS`` (Wang et
al., SMI 2010) and ``TABLE3_ATTACKS`` (the paper's Table III), all in ``PRESETS``;
:func:`resolve_presets` reads a spec such as ``"paper"`` or ``"A,B,table3"``, and
:func:`find_attack` a preset or function name. ``boundary_vertex_mask`` and
``umbrella_matrix`` are the mesh helpers that the smoothing attacks are built from.
"""

from collections.abc import Callable

from ._mesh import boundary_vertex_mask, clean_mesh, umbrella_matrix
from .combined import compose, liris_attacks, paper_attacks, table3_attacks
from .cropping import cropping
from .noise import liris_noise, uniform_noise
from .presets import (
    LIRIS_ATTACKS,
    PAPER_ATTACKS,
    PRESET_SETS,
    PRESETS,
    TABLE3_ATTACKS,
    find_attack,
    preset,
    resolve_presets,
)
from .quantization import quantization
from .reordering import reordering
from .similarity import liris_similarity, random_similarity, similarity_transform
from .simplification import simplification
from .smoothing import laplacian_smoothing, taubin_smoothing
from .subdivision import loop_subdivision, midpoint_subdivision, sqrt3_subdivision

ATTACKS: dict[str, Callable] = {
    "similarity_transform": similarity_transform,
    "random_similarity": random_similarity,
    "liris_similarity": liris_similarity,
    "uniform_noise": uniform_noise,
    "liris_noise": liris_noise,
    "taubin_smoothing": taubin_smoothing,
    "laplacian_smoothing": laplacian_smoothing,
    "quantization": quantization,
    "simplification": simplification,
    "loop_subdivision": loop_subdivision,
    "sqrt3_subdivision": sqrt3_subdivision,
    "midpoint_subdivision": midpoint_subdivision,
    "cropping": cropping,
    "reordering": reordering,
    "compose": compose,
}

__all__ = [
    "ATTACKS",
    "LIRIS_ATTACKS",
    "PAPER_ATTACKS",
    "PRESETS",
    "PRESET_SETS",
    "TABLE3_ATTACKS",
    "boundary_vertex_mask",
    "clean_mesh",
    "compose",
    "cropping",
    "find_attack",
    "laplacian_smoothing",
    "liris_attacks",
    "liris_noise",
    "liris_similarity",
    "loop_subdivision",
    "midpoint_subdivision",
    "paper_attacks",
    "preset",
    "quantization",
    "random_similarity",
    "reordering",
    "resolve_presets",
    "similarity_transform",
    "simplification",
    "sqrt3_subdivision",
    "table3_attacks",
    "taubin_smoothing",
    "umbrella_matrix",
    "uniform_noise",
]
