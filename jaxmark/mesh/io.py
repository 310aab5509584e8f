"""Triangle-mesh I/O: the :class:`Mesh` container, :func:`load_mesh` and :func:`save_mesh`.

This module is the public entry point; the code lives in one module per job:
:mod:`.mesh_type` (the container), :mod:`.loaders` and :mod:`.fixups` (reading),
:mod:`.writers` and :mod:`.atomic` (writing), :mod:`.formats` and :mod:`.errors`.

A :class:`Mesh` is an immutable pair of arrays, ``vertices`` (n, 3) float64 and ``faces``
(m, 3) int64, plus :class:`MeshAttributes`: whatever else the file carried (normals, colours,
UVs, material, extra PLY properties, source format) so that :func:`save_mesh` can write it back.

Loading goes through trimesh with ``process=False, maintain_order=True``: the file's vertices
are kept in the file's order, unreferenced ones included, and nothing is merged or removed.
Polygons with more than three corners (OBJ, OFF, PLY quads and n-gons) are triangulated by
trimesh; the mesh then has more faces than the file had lines. Every problem with the input
raises :class:`MeshError` with one line naming the file and the problem.

Saving picks the format from the extension and writes atomically (a temporary file in the
target's directory, flushed and fsynced, then renamed onto the target), never over an
existing file unless ``overwrite=True``.

What each format keeps (load and save):

======  ===========================  =========  ========  =======  =======  ====  ========
format  coordinates                  order      normals   v. col.  f. col.  UV    material
======  ===========================  =========  ========  =======  =======  ====  ========
OBJ     text, 17 significant digits  kept [1]   yes       RGB [2]  no       yes   .mtl [3]
PLY     float64 ``double`` [4]       kept       yes       RGBA     RGBA     yes   no
OFF     text, 17 significant digits  kept       no        no [5]   no       no    no
STL     float32 (format limit)       soup [6]   no        no       no       no    no
GLB     float32 (glTF limit)         kept       float32   RGBA     no       f32   yes
======  ===========================  =========  ========  =======  =======  ====  ========

[1] For plain ``v``/``f`` files trimesh keeps every vertex in file order. Where faces carry
    ``vt``/``vn`` indices trimesh's reader drops trailing unreferenced vertices, drops all
    UVs/normals when an earlier vertex is unreferenced, and picks a median index at seams, so
    :func:`load_mesh` rebuilds vertices, UVs, normals and colours from the file's own
    ``v``/``vt``/``vn`` lines (faces and materials still come from trimesh). A per-vertex UV
    cannot hold a seam: a vertex used with several ``vt``/``vn`` indices keeps the first one,
    with a :class:`MeshIOWarning`. An unreferenced vertex gets UV (0, 0) unless the file
    numbers ``vt`` like ``v`` (as :func:`save_mesh` writes it), which keeps every UV.
[2] ``v x y z r g b``: alpha is not stored (warned when it is not 255).
[3] The ``.mtl`` file (and texture image, if any) is written next to the OBJ, named after it.
[4] Binary and ASCII PLY both store x, y, z (and normals, UVs) as ``double``: exact round trip.
    Extra per-vertex and per-face scalar properties keep their own PLY type.
[5] trimesh's OFF reader ignores colour columns, so nothing but geometry survives OFF.
[6] STL has no shared vertices: it stores three float32 corners per face. Loading an STL gives
    a triangle soup (3m vertices, faces ``arange(3m).reshape(m, 3)``); saving drops
    unreferenced vertices and every attribute. ``embed`` and ``detect`` analyse the welded
    surface (:func:`jaxmark.mesh.weld.analysis_faces`) and move every copy of a corner
    together, so a soup stays a closed soup; other tools may need the vertices merged.

Attributes a format cannot hold are dropped on save with a :class:`MeshIOWarning`.

Scenes: a file holding several geometries is accepted only when they all share one vertex
array (an OBJ whose faces trimesh splits by ``usemtl``/``g``/``o`` while keeping the file's
vertex order); their faces are then concatenated in trimesh's geometry order (which need not
be the file's face order) and a warning says so. Several independent geometries (e.g. a GLB
with two meshes) raise :class:`MeshError`: merge them with a mesh tool first; jaxmark
watermarks one surface.
"""

from __future__ import annotations

from jaxmark.mesh.errors import MeshError, MeshIOWarning
from jaxmark.mesh.formats import FORMATS
from jaxmark.mesh.loaders import load_mesh
from jaxmark.mesh.mesh_type import Mesh, MeshAttributes
from jaxmark.mesh.writers import save_mesh

__all__ = [
    "FORMATS",
    "Mesh",
    "MeshAttributes",
    "MeshError",
    "MeshIOWarning",
    "load_mesh",
    "save_mesh",
]
