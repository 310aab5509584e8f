"""A zoo of procedural test shapes, each an analytic surface sampled at a chosen resolution.

Every shape is a fixed analytic surface (a parametric map or the zero set of an implicit
function), so the same surface can be tessellated at any resolution and in independent
ways: that is what a test of tessellation independence needs. ``n`` is the approximate
vertex count; two values of ``n`` sample the same surface, never a rescaled one.
``jitter > 0`` (drawn from ``seed``) gives a second, independent tessellation of the same
surface: the parameter samples move tangentially (each ring gets a random phase, each
vertex a random offset of up to ``jitter / 2`` of the local spacing; for the sphere-based
shapes the sampling sphere is also randomly rotated; for the implicit genus-2 surface the
sampling lattice is randomly rotated and shifted). ``relief`` scales the bumps (1, the
default, gives a relief of a few % of the size; 0 gives the smooth base surface).

The shapes are deliberately asymmetric (no mirror or rotational symmetry: the
normalization's sign rule reads the third moments of the surface), carry relief for a
watermark to live in, and are clean meshes: outward-facing, consistently oriented
triangles, no degenerate faces, no duplicate or unreferenced vertices. Each function
returns ``(vertices (n, 3) float64, faces (m, 3) int64)``; :data:`ZOO` maps a name to its
function and :data:`TOPOLOGY` gives the expected ``(genus, boundary loops, components)``.
"""

from __future__ import annotations

from collections.abc import Callable

from jaxmark.mesh.zoo.blobs import coarse_blob, fine_blob, three_bodies
from jaxmark.mesh.zoo.common import MeshArrays
from jaxmark.mesh.zoo.genus2 import double_torus
from jaxmark.mesh.zoo.parametric import open_hemisphere, open_tube, relief_plate, torus
from jaxmark.mesh.zoo.swept import bent_capsule, c_shape

__all__ = [
    "TOPOLOGY",
    "ZOO",
    "bent_capsule",
    "c_shape",
    "coarse_blob",
    "double_torus",
    "fine_blob",
    "open_hemisphere",
    "open_tube",
    "relief_plate",
    "three_bodies",
    "torus",
    "zoo_mesh",
]


ZOO: dict[str, Callable[..., MeshArrays]] = {
    "torus": torus,
    "genus2": double_torus,
    "tube": open_tube,
    "hemisphere": open_hemisphere,
    "plate": relief_plate,
    "capsule": bent_capsule,
    "c_shape": c_shape,
    "components": three_bodies,
    "coarse": coarse_blob,
    "fine": fine_blob,
}
"""Name -> shape function; its defaults give 5k-30k vertices ("coarse" ~1k, "fine" ~200k)."""

TOPOLOGY: dict[str, tuple[int, int, int]] = {
    "torus": (1, 0, 1),
    "genus2": (2, 0, 1),
    "tube": (0, 2, 1),
    "hemisphere": (0, 1, 1),
    "plate": (0, 1, 1),
    "capsule": (0, 0, 1),
    "c_shape": (0, 0, 1),
    "components": (0, 0, 3),
    "coarse": (0, 0, 1),
    "fine": (0, 0, 1),
}
"""Name -> (total genus, number of boundary loops, number of connected components)."""


def zoo_mesh(name: str, **kwargs) -> MeshArrays:
    """The zoo shape ``name`` (a key of :data:`ZOO`), built with ``kwargs`` (``n``,
    ``jitter``, ``seed``, ``relief``).

    >>> v, f = zoo_mesh("coarse")
    >>> v.shape, f.shape, v.dtype, f.dtype
    ((1002, 3), (2000, 3), dtype('float64'), dtype('int64'))
    >>> len(zoo_mesh("coarse", n=4000)[0]), len(zoo_mesh("coarse", jitter=0.3, seed=1)[0])
    (4002, 1002)
    """
    try:
        fun = ZOO[name]
    except KeyError:
        raise ValueError(f"unknown zoo shape {name!r}; known: {', '.join(ZOO)}") from None
    return fun(**kwargs)
