"""jaxmark.attacks: the attacks of the paper's experiments and of the LIRIS benchmark.

Every attack is a pure function on plain arrays::

    new_vertices, new_faces = attack(vertices, faces, *, **params, seed=seed)

with ``vertices`` an ``(n, 3)`` float64 array and ``faces`` an ``(m, 3)`` int64 array;
random attacks draw from ``numpy.random.default_rng(seed)``, deterministic ones accept
and ignore ``seed``. Inputs are never modified; outputs are valid triangle meshes
(indices in range, no degenerate or duplicate faces; decimation output repaired to be
edge-manifold).

``ATTACKS`` maps names to the functions; ``PAPER_ATTACKS`` (Konstantinides et al.,
IEEE TMM 2009, Table I, each followed by a random similarity) and ``LIRIS_ATTACKS``
(Wang et al., SMI 2010) map preset names to ``(function, params)``.
"""

from collections.abc import Callable

from ._mesh import clean_mesh
from .combined import compose, liris_attacks, paper_attacks
from .cropping import cropping
from .noise import liris_noise, uniform_noise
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

PAPER_ATTACKS: dict[str, tuple[Callable, dict]] = paper_attacks(similarity=True)
LIRIS_ATTACKS: dict[str, tuple[Callable, dict]] = liris_attacks()

__all__ = [
    "ATTACKS",
    "LIRIS_ATTACKS",
    "PAPER_ATTACKS",
    "clean_mesh",
    "compose",
    "cropping",
    "laplacian_smoothing",
    "liris_attacks",
    "liris_noise",
    "liris_similarity",
    "loop_subdivision",
    "midpoint_subdivision",
    "paper_attacks",
    "quantization",
    "random_similarity",
    "reordering",
    "similarity_transform",
    "simplification",
    "sqrt3_subdivision",
    "taubin_smoothing",
    "uniform_noise",
]
