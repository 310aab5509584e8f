"""Triangle-mesh I/O: the :class:`Mesh` container, :func:`load_mesh` and :func:`save_mesh`.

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
    unreferenced vertices and every attribute. Merge duplicate vertices yourself if you need
    connectivity.

Attributes a format cannot hold are dropped on save with a :class:`MeshIOWarning`.

Scenes: a file holding several geometries is accepted only when they all share one vertex
array (an OBJ whose faces trimesh splits by ``usemtl``/``g``/``o`` while keeping the file's
vertex order); their faces are then concatenated in trimesh's geometry order (which need not
be the file's face order) and a warning says so. Several independent geometries (e.g. a GLB
with two meshes) raise :class:`MeshError`: merge them with a mesh tool first; jaxmark
watermarks one surface.
"""

from __future__ import annotations

import dataclasses
import io
import os
import re
import tempfile
import types
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import trimesh

__all__ = [
    "FORMATS",
    "Mesh",
    "MeshAttributes",
    "MeshError",
    "MeshIOWarning",
    "load_mesh",
    "save_mesh",
]

#: Extensions (lower case, no dot) that :func:`load_mesh` and :func:`save_mesh` handle.
FORMATS = ("obj", "ply", "off", "stl", "glb")

# PLY scalar types by numpy dtype, and the numpy dtypes an extra property may have.
_PLY_TYPES = {
    np.dtype("int8"): "char",
    np.dtype("uint8"): "uchar",
    np.dtype("int16"): "short",
    np.dtype("uint16"): "ushort",
    np.dtype("int32"): "int",
    np.dtype("uint32"): "uint",
    np.dtype("float32"): "float",
    np.dtype("float64"): "double",
}
# PLY property names that MeshAttributes fields already stand for.
_PLY_VERTEX_RESERVED = frozenset(
    "x y z nx ny nz red green blue alpha texture_u texture_v u v s t".split()
)
_PLY_FACE_RESERVED = frozenset("vertex_indices vertex_index red green blue alpha texcoord".split())
_PLY_UV_NAMES = (("texture_u", "texture_v"), ("u", "v"), ("s", "t"))


class MeshError(ValueError):
    """An invalid mesh or an unreadable mesh file; the message is one line."""


class MeshIOWarning(UserWarning):
    """Something in a file could not be read or written exactly (details in the message)."""


def _warn(message: str) -> None:
    warnings.warn(message, MeshIOWarning, stacklevel=3)


def _count(k: int, singular: str, plural: str | None = None) -> str:
    return f"{k} {singular if k == 1 else (plural or singular + 's')}"


def _frozen(array: np.ndarray) -> np.ndarray:
    array.setflags(write=False)
    return array


def _as_array(value: Any, dtype: Any, name: str) -> np.ndarray:
    """A C-contiguous copy of ``value`` as ``dtype`` (the caller's array stays writable)."""
    try:
        return np.array(value, dtype=dtype, order="C", copy=True)
    except (TypeError, ValueError) as exc:
        raise MeshError(f"{name} cannot be converted to {np.dtype(dtype).name}: {exc}") from None


def _as_index_array(value: Any, name: str) -> np.ndarray:
    array = np.asarray(value)
    if array.dtype.kind == "f":
        if not np.all(np.isfinite(array)) or not np.all(array == np.round(array)):
            raise MeshError(f"{name} must be integers, got non-integral {array.dtype} values")
    elif array.size and array.dtype.kind not in "iu":
        raise MeshError(f"{name} must be integers, got dtype {array.dtype}")
    return _as_array(array, np.int64, name)


def _as_colors(value: Any, count: int, name: str) -> np.ndarray:
    """(count, 3|4) colours, uint8 0-255 or float 0-1, as (count, 4) uint8 RGBA."""
    colors = np.asarray(value)
    if colors.ndim != 2 or colors.shape[0] != count or colors.shape[1] not in (3, 4):
        raise MeshError(f"{name} must have shape ({count}, 3) or ({count}, 4), got {colors.shape}")
    if colors.dtype.kind == "f":
        if not np.all(np.isfinite(colors)):
            raise MeshError(f"{name} contain NaN or Inf")
        colors = np.round(np.clip(colors, 0.0, 1.0) * 255.0)
    elif colors.dtype.kind not in "iu" or colors.min() < 0 or colors.max() > 255:
        raise MeshError(f"{name} must be uint8 0-255 or float 0-1")
    colors = colors.astype(np.uint8)
    if colors.shape[1] == 3:
        colors = np.column_stack([colors, np.full(count, 255, np.uint8)])
    return np.ascontiguousarray(colors)


@dataclass(frozen=True, eq=False)
class MeshAttributes:
    """Everything a mesh file carries besides vertex positions and triangle indices.

    All fields are optional; array fields are stored as read-only copies. Their sizes are
    checked against the mesh by :class:`Mesh`.

    Attributes:
        vertex_normals: (n, 3) float64 normals stored in the file, or None.
        recompute_normals: True when the mesh should carry normals but the stored ones no
            longer match the vertices (set by :meth:`Mesh.with_vertices`); :func:`save_mesh`
            then writes normals computed from the current vertices.
        vertex_colors: (n, 4) uint8 RGBA, or None. (n, 3) or float 0-1 input is converted.
        face_colors: (m, 4) uint8 RGBA, or None.
        uv: (n, 2) float64 texture coordinates, or None.
        material: a trimesh material (``SimpleMaterial``/``PBRMaterial``) or None. Not copied.
        vertex_properties: extra per-vertex scalar PLY properties, name -> (n,) array of a
            PLY type (int8/16/32, uint8/16/32, float32/64).
        face_properties: extra per-face scalar PLY properties, name -> (m,) array.
        source_format: the format the mesh was loaded from (one of :data:`FORMATS`), or None.
        ply_encoding: for a PLY source, ``"ascii"``, ``"binary_little_endian"`` or
            ``"binary_big_endian"``; :func:`save_mesh` keeps ASCII PLY as ASCII by default.
    """

    vertex_normals: np.ndarray | None = None
    recompute_normals: bool = False
    vertex_colors: np.ndarray | None = None
    face_colors: np.ndarray | None = None
    uv: np.ndarray | None = None
    material: Any = None
    vertex_properties: Mapping[str, np.ndarray] = field(default_factory=dict)
    face_properties: Mapping[str, np.ndarray] = field(default_factory=dict)
    source_format: str | None = None
    ply_encoding: str | None = None

    def __post_init__(self) -> None:
        def put(name: str, value: Any) -> None:
            object.__setattr__(self, name, value)

        if self.vertex_normals is not None:
            normals = _as_array(self.vertex_normals, np.float64, "vertex_normals")
            if normals.ndim != 2 or normals.shape[1] != 3:
                raise MeshError(f"vertex_normals must have shape (n, 3), got {normals.shape}")
            put("vertex_normals", _frozen(normals))
        if self.vertex_colors is not None:
            count = np.shape(self.vertex_colors)[0] if np.ndim(self.vertex_colors) else -1
            put("vertex_colors", _frozen(_as_colors(self.vertex_colors, count, "vertex_colors")))
        if self.face_colors is not None:
            count = np.shape(self.face_colors)[0] if np.ndim(self.face_colors) else -1
            put("face_colors", _frozen(_as_colors(self.face_colors, count, "face_colors")))
        if self.uv is not None:
            uv = _as_array(self.uv, np.float64, "uv")
            if uv.ndim != 2 or uv.shape[1] != 2:
                raise MeshError(f"uv must have shape (n, 2), got {uv.shape}")
            if not np.all(np.isfinite(uv)):
                raise MeshError("uv contain NaN or Inf")
            put("uv", _frozen(uv))
        put("recompute_normals", bool(self.recompute_normals))
        for kind, reserved in (("vertex", _PLY_VERTEX_RESERVED), ("face", _PLY_FACE_RESERVED)):
            props = {}
            for name, value in dict(getattr(self, f"{kind}_properties")).items():
                if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z_][\w-]*", name):
                    raise MeshError(f"{kind} property name {name!r} is not a PLY identifier")
                if name in reserved:
                    raise MeshError(
                        f"{kind} property {name!r} is reserved (a MeshAttributes field)"
                    )
                array = np.array(value, order="C", copy=True)
                if array.ndim != 1:
                    raise MeshError(f"{kind} property {name!r} must be 1-D, got {array.shape}")
                if array.dtype not in _PLY_TYPES:
                    raise MeshError(
                        f"{kind} property {name!r} has dtype {array.dtype}; PLY allows "
                        + ", ".join(d.name for d in _PLY_TYPES)
                    )
                props[name] = _frozen(array)
            put(f"{kind}_properties", types.MappingProxyType(props))
        if self.source_format is not None and self.source_format not in FORMATS:
            raise MeshError(f"source_format must be one of {FORMATS}, got {self.source_format!r}")

    def names(self) -> list[str]:
        """Names of the attributes that are set, e.g. ``["uv", "vertex_colors"]``."""
        out = [
            name
            for name in ("vertex_normals", "vertex_colors", "face_colors", "uv", "material")
            if getattr(self, name) is not None
        ]
        if self.recompute_normals and self.vertex_normals is None:
            out.append("vertex_normals (recomputed on save)")
        out += [f"vertex property {k!r}" for k in self.vertex_properties]
        out += [f"face property {k!r}" for k in self.face_properties]
        return out


@dataclass(frozen=True, eq=False, repr=False)
class Mesh:
    """An immutable triangle mesh.

    Args:
        vertices: (n, 3) vertex positions, converted to a read-only float64 copy.
        faces: (m, 3) vertex indices per triangle, converted to a read-only int64 copy.
        attributes: everything else the mesh carries (see :class:`MeshAttributes`).

    Raises:
        MeshError: (one line) wrong shapes, no faces, NaN/Inf coordinates, negative or
            out-of-range indices, a face that repeats a vertex, or attribute arrays whose
            lengths do not match n or m.

    Unreferenced vertices are allowed (the bunny OBJ has 1,113) and kept.
    """

    vertices: np.ndarray
    faces: np.ndarray
    attributes: MeshAttributes = field(default_factory=MeshAttributes)

    def __post_init__(self) -> None:
        vertices = _as_array(self.vertices, np.float64, "vertices")
        if vertices.ndim != 2 or vertices.shape[1] != 3:
            raise MeshError(f"vertices must have shape (n, 3), got {vertices.shape}")
        faces = _as_index_array(self.faces, "faces")
        if faces.ndim != 2 or faces.shape[1] != 3:
            raise MeshError(f"faces must have shape (m, 3), got {faces.shape}")
        n, m = len(vertices), len(faces)
        if m == 0:
            raise MeshError(f"no faces ({n} vertices only: a point cloud, not a mesh)")
        finite = np.isfinite(vertices).all(axis=1)
        if not finite.all():
            bad = np.flatnonzero(~finite)
            raise MeshError(
                f"{_count(len(bad), 'vertex', 'vertices')} with NaN or Inf coordinates "
                f"(first: vertex {bad[0]})"
            )
        low, high = int(faces.min()), int(faces.max())
        if low < 0:
            row = int(np.flatnonzero((faces < 0).any(axis=1))[0])
            raise MeshError(f"negative vertex index {low} (first in face {row})")
        if high >= n:
            row = int(np.flatnonzero((faces >= n).any(axis=1))[0])
            raise MeshError(
                f"vertex index {high} out of range for {n} vertices (first in face {row})"
            )
        repeated = (
            (faces[:, 0] == faces[:, 1])
            | (faces[:, 1] == faces[:, 2])
            | (faces[:, 0] == faces[:, 2])
        )
        if repeated.any():
            row = int(np.flatnonzero(repeated)[0])
            raise MeshError(
                f"{_count(int(repeated.sum()), 'degenerate face')} repeating a vertex "
                f"(first: face {row} = {faces[row].tolist()})"
            )
        attributes = self.attributes
        if attributes is None:
            attributes = MeshAttributes()
        if not isinstance(attributes, MeshAttributes):
            raise MeshError(f"attributes must be MeshAttributes, got {type(attributes).__name__}")
        for name, count, what in (
            ("vertex_normals", n, "vertices"),
            ("vertex_colors", n, "vertices"),
            ("uv", n, "vertices"),
            ("face_colors", m, "faces"),
        ):
            value = getattr(attributes, name)
            if value is not None and len(value) != count:
                raise MeshError(f"{name} has {len(value)} rows for {count} {what}")
        for kind, count in (("vertex", n), ("face", m)):
            for name, value in getattr(attributes, f"{kind}_properties").items():
                if len(value) != count:
                    raise MeshError(f"{kind} property {name!r} has {len(value)} values for {count}")
        object.__setattr__(self, "vertices", _frozen(vertices))
        object.__setattr__(self, "faces", _frozen(faces))
        object.__setattr__(self, "attributes", attributes)

    @property
    def n_vertices(self) -> int:
        """Number of vertices n, unreferenced ones included."""
        return len(self.vertices)

    @property
    def n_faces(self) -> int:
        """Number of triangles m."""
        return len(self.faces)

    def with_vertices(self, new_vertices: Any) -> Mesh:
        """A copy with ``new_vertices`` (n, 3) and the same faces and attributes.

        Stored vertex normals no longer describe the moved surface: the copy drops them and
        sets ``recompute_normals``, so :func:`save_mesh` writes normals computed from
        ``new_vertices``. Every other attribute is kept as it is.

        Raises:
            MeshError: ``new_vertices`` is not (n, 3) with the same n, or not finite.
        """
        shape = np.shape(new_vertices)
        if shape != (self.n_vertices, 3):
            raise MeshError(f"with_vertices needs shape ({self.n_vertices}, 3), got {shape}")
        attributes = self.attributes
        if attributes.vertex_normals is not None or attributes.recompute_normals:
            attributes = dataclasses.replace(
                attributes, vertex_normals=None, recompute_normals=True
            )
        return Mesh(new_vertices, self.faces, attributes)

    def __repr__(self) -> str:
        extra = ", ".join(self.attributes.names()) or "none"
        source = self.attributes.source_format
        return (
            f"Mesh(n_vertices={self.n_vertices}, n_faces={self.n_faces}, "
            f"attributes=[{extra}], source_format={source!r})"
        )


# --------------------------------------------------------------------------------------------
# loading


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    if len(text) > 200:
        text = text[:197] + "..."
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def _format_of(path: Path) -> str:
    fmt = path.suffix.lower().lstrip(".")
    if fmt not in FORMATS:
        raise MeshError(
            f"{path}: unsupported extension {path.suffix!r} (supported: "
            + ", ".join("." + f for f in FORMATS)
            + ")"
        )
    return fmt


def load_mesh(path: str | os.PathLike[str]) -> Mesh:
    """Load a triangle mesh from an OBJ, PLY, OFF, STL or GLB file.

    The file's vertices come back in the file's order, unreferenced ones included (read with
    trimesh ``process=False, maintain_order=True``); quads and larger polygons are triangulated
    by trimesh. See the module docstring for what each format keeps, how scenes are handled,
    and the OBJ ``vt``/``vn`` caveats (warned about with :class:`MeshIOWarning`).

    Args:
        path: the file; its extension (case-insensitive) picks the reader.

    Returns:
        The :class:`Mesh`: vertices (n, 3) float64, faces (m, 3) int64, and
        ``attributes`` with the normals, colours, UVs, material, extra PLY properties,
        ``source_format`` and (PLY) ``ply_encoding`` the file held.

    Raises:
        MeshError: one line naming the file and the problem: missing or empty file, a
            directory, unsupported extension, unparsable content, several independent
            geometries, no faces (a point cloud, or e.g. a triangle-strip PLY that trimesh
            reads as empty), NaN/Inf coordinates, negative or out-of-range indices, or
            degenerate faces.
    """
    path = Path(path)
    if not path.exists():
        raise MeshError(f"{path}: no such file")
    if not path.is_file():
        raise MeshError(f"{path}: not a regular file")
    fmt = _format_of(path)
    if path.stat().st_size == 0:
        raise MeshError(f"{path}: empty file")
    options: dict[str, Any] = {"process": False, "maintain_order": True}
    if fmt == "ply":
        options["fix_texture"] = False  # otherwise trimesh re-indexes vertices along UV seams
    try:
        with warnings.catch_warnings():
            # trimesh's OBJ UV matching emits numpy "All-NaN slice" warnings; we warn ourselves.
            warnings.simplefilter("ignore", RuntimeWarning)
            scene = trimesh.load_scene(str(path), file_type=fmt, **options)
    except MemoryError:
        raise
    except Exception as exc:  # trimesh raises anything from KeyError to struct.error
        if isinstance(exc, IndexError):  # trimesh indexes its vertex array with the faces
            raise MeshError(
                f"{path}: a face index is out of range of the vertex list "
                f"(trimesh: {_one_line(exc)}; 0-based)"
            ) from exc
        raise MeshError(f"{path}: cannot read as {fmt.upper()}: {_one_line(exc)}") from exc

    try:
        tmesh, transform = _single_geometry(scene, path, fmt)
        mesh = _mesh_from_trimesh(tmesh, transform, fmt)
        if fmt == "ply":
            mesh = _with_ply_attributes(mesh, tmesh, path)
        elif fmt == "obj":
            mesh = _check_obj(mesh, path)
    except MeshError as exc:
        raise MeshError(f"{path}: {exc}") from None
    return mesh


def _geometry_nodes(scene: Any) -> list[tuple[Any, np.ndarray]]:
    """(geometry, 4x4 transform) for each placement of a geometry in the scene graph."""
    placed = []
    for node in scene.graph.nodes_geometry:
        transform, name = scene.graph[node]
        if name in scene.geometry:
            placed.append((scene.geometry[name], np.asarray(transform, dtype=np.float64)))
    if not placed:  # some loaders fill geometry without a graph
        placed = [(g, np.eye(4)) for g in scene.geometry.values()]
    return placed


def _no_faces_message(geometry: Any, fmt: str) -> str:
    n = len(getattr(geometry, "vertices", ()))
    raw = getattr(geometry, "metadata", {}).get("_ply_raw") if geometry is not None else None
    if fmt == "ply" and raw:
        found = ", ".join(f"{name} x{element.get('length', '?')}" for name, element in raw.items())
        others = [name for name in raw if name not in ("vertex", "face")]
        if others and not raw.get("face", {}).get("length"):
            return (
                f"no faces read (PLY elements: {found}); only a 'face' element of index lists "
                "is supported: triangle strips and other encodings read as empty, "
                "convert the file to a plain triangle list"
            )
        return f"no faces (PLY elements: {found}; a point cloud, not a mesh)"
    if geometry is None or n == 0:
        return (
            f"no vertices or faces found (not a mesh in {fmt.upper()} format, "
            "or one that trimesh reads as empty)"
        )
    return f"no faces ({n} vertices only: a point cloud, not a mesh)"


def _single_geometry(scene: Any, path: Path, fmt: str) -> tuple[Any, np.ndarray]:
    placed = _geometry_nodes(scene)
    meshes = [(g, t) for g, t in placed if isinstance(g, trimesh.Trimesh) and len(g.faces)]
    if not meshes:
        if any(hasattr(g, "entities") for g, _ in placed):  # a trimesh Path
            raise MeshError("no faces (only lines/curves)")
        raise MeshError(_no_faces_message(placed[0][0] if placed else None, fmt))
    if len(meshes) == 1:
        return meshes[0]
    first, transform = meshes[0]
    shared = all(
        len(g.vertices) == len(first.vertices)
        and np.array_equal(t, transform)
        and np.array_equal(g.vertices, first.vertices)
        for g, t in meshes[1:]
    )
    if not shared:
        raise MeshError(
            f"{len(meshes)} separate geometries in one file; jaxmark needs a single mesh "
            "(merge them with a mesh tool first)"
        )
    _warn(
        f"{path}: {len(meshes)} face groups (materials/groups/objects) sharing one vertex "
        "array were merged; face order follows trimesh's grouping, per-group materials "
        "other than the first are dropped"
    )
    return _merge_groups([g for g, _ in meshes]), transform


def _merge_groups(groups: list[Any]) -> Any:
    """One trimesh.Trimesh from face groups over the same vertices (OBJ split by material)."""
    first = groups[0]
    n = len(first.vertices)
    faces = np.concatenate([np.asarray(g.faces) for g in groups])
    uv = normals = None
    material = None
    for g in groups:
        used = np.unique(np.asarray(g.faces))
        visual_uv = getattr(g.visual, "uv", None)
        if visual_uv is not None and len(visual_uv) == n:
            uv = np.zeros((n, 2)) if uv is None else uv
            uv[used] = np.asarray(visual_uv)[used]
        if "vertex_normals" in g._cache:
            normals = np.zeros((n, 3)) if normals is None else normals
            normals[used] = np.asarray(g._cache["vertex_normals"])[used]
        if material is None and not _is_placeholder_material(getattr(g.visual, "material", None)):
            material = g.visual.material
    merged = trimesh.Trimesh(
        np.asarray(first.vertices), faces, process=False, vertex_normals=normals
    )
    if uv is not None or material is not None:
        merged.visual = trimesh.visual.TextureVisuals(uv=uv, material=_material_or_blank(material))
    elif getattr(first.visual, "kind", None) == "vertex":
        merged.visual = trimesh.visual.ColorVisuals(
            merged, vertex_colors=first.visual.vertex_colors
        )
    return merged


def _is_placeholder_material(material: Any) -> bool:
    """True for None and for the blank materials trimesh invents for a bare UV array.

    That is trimesh's ``empty_material()`` (an unnamed SimpleMaterial without MTL values,
    made by the OBJ reader) and a PBRMaterial holding nothing but ``doubleSided=False``
    (what a GLB written from UVs without a material reads back as).
    """
    if material is None:
        return True
    if type(material) is trimesh.visual.material.SimpleMaterial:
        return vars(material).get("_name") is None and not getattr(material, "kwargs", None)
    if type(material) is trimesh.visual.material.PBRMaterial:
        data = getattr(material, "_data", None)
        return isinstance(data, dict) and all(
            value is None or (key == "doubleSided" and value is False)
            for key, value in data.items()
        )
    return False


def _material_or_blank(material: Any) -> Any:
    # TextureVisuals(material=None) makes a placeholder image, which needs Pillow.
    return trimesh.visual.material.PBRMaterial() if material is None else material


def _mesh_from_trimesh(tmesh: Any, transform: np.ndarray, fmt: str) -> Mesh:
    vertices = np.array(tmesh.vertices, dtype=np.float64)
    normals = None
    if "vertex_normals" in tmesh._cache:  # only present when the file stored normals
        normals = np.array(tmesh._cache["vertex_normals"], dtype=np.float64)
        if normals.shape != vertices.shape:
            normals = None
    if not np.array_equal(transform, np.eye(4)):  # a GLB node placement: apply it
        vertices = vertices @ transform[:3, :3].T + transform[:3, 3]
        if normals is not None:
            normals = normals @ np.linalg.inv(transform[:3, :3])
            length = np.linalg.norm(normals, axis=1, keepdims=True)
            normals = np.divide(normals, length, out=np.zeros_like(normals), where=length > 0)
    n, m = len(vertices), len(tmesh.faces)
    visual = tmesh.visual
    vertex_colors = face_colors = uv = material = None
    kind = getattr(visual, "kind", None)
    if isinstance(visual, trimesh.visual.ColorVisuals):
        if kind == "vertex":
            vertex_colors = np.asarray(visual.vertex_colors)
        elif kind == "face":
            face_colors = np.asarray(visual.face_colors)
    else:
        visual_uv = getattr(visual, "uv", None)
        if visual_uv is not None and np.shape(visual_uv) == (n, 2):
            uv = np.asarray(visual_uv, dtype=np.float64)
        if not _is_placeholder_material(getattr(visual, "material", None)):
            material = visual.material
        color = getattr(visual, "vertex_attributes", {}).get("color")
        if color is not None and len(color) == n:
            vertex_colors = np.asarray(color)
    if vertex_colors is not None and len(vertex_colors) != n:
        vertex_colors = None
    if face_colors is not None and len(face_colors) != m:
        face_colors = None
    attributes = MeshAttributes(
        vertex_normals=normals,
        vertex_colors=vertex_colors,
        face_colors=face_colors,
        uv=uv,
        material=material,
        source_format=fmt,
    )
    return Mesh(vertices, np.asarray(tmesh.faces), attributes)


def _ply_columns(element: Mapping[str, Any]) -> dict[str, np.ndarray]:
    """Name -> array for one element of trimesh's raw PLY structure: (k,) scalars, (k, c) lists."""
    data = element.get("data")
    out: dict[str, np.ndarray] = {}
    if isinstance(data, dict):
        for name, value in data.items():
            value = np.asarray(value)
            is_list = "," in str(element["properties"].get(name, ""))
            out[name] = value if is_list or value.ndim != 2 or value.shape[1] != 1 else value[:, 0]
    elif isinstance(data, np.ndarray) and data.dtype.names:
        for name in data.dtype.names:
            value = data[name]
            if value.dtype.names and "f1" in value.dtype.names:  # list: (count, values)
                value = value["f1"]
            out[name] = np.asarray(value)
    return out


def _ply_encoding(path: Path) -> str | None:
    with open(path, "rb") as handle:
        head = handle.read(4096)
    match = re.search(rb"^format\s+(\w+)", head, re.MULTILINE)
    return match.group(1).decode("ascii", "replace") if match else None


def _with_ply_attributes(mesh: Mesh, tmesh: Any, path: Path) -> Mesh:
    """Attributes read from the raw PLY elements: exact colours, UVs, normals, extra properties."""
    raw = tmesh.metadata.get("_ply_raw") or {}
    vertex = _ply_columns(raw.get("vertex", {}))
    face = _ply_columns(raw.get("face", {}))
    n, m = mesh.n_vertices, mesh.n_faces
    changes: dict[str, Any] = {"ply_encoding": _ply_encoding(path)}
    if all(len(v) == n for v in vertex.values()):
        if all(k in vertex for k in ("nx", "ny", "nz")):
            changes["vertex_normals"] = np.column_stack([vertex[k] for k in ("nx", "ny", "nz")])
        colors = _ply_colors(vertex)
        if colors is not None:
            changes["vertex_colors"] = colors
        for u, v in _PLY_UV_NAMES:
            if u in vertex and v in vertex:
                changes["uv"] = np.column_stack([vertex[u], vertex[v]]).astype(np.float64)
                break
        props, dropped = _ply_extras(vertex, _PLY_VERTEX_RESERVED)
        changes["vertex_properties"] = props
        if dropped:
            _warn(f"{path}: PLY vertex list properties {dropped} are not kept")
    if face and all(len(v) == m for v in face.values()):
        colors = _ply_colors(face)
        if colors is not None:
            changes["face_colors"] = colors
        if "texcoord" in face and "uv" not in changes:
            uv = _corner_uv_to_vertex(np.asarray(face["texcoord"], np.float64), mesh.faces, n)
            if uv is None:
                _warn(f"{path}: per-corner PLY texcoords differ at shared vertices: UVs dropped")
            else:
                changes["uv"] = uv
        props, dropped = _ply_extras(face, _PLY_FACE_RESERVED)
        changes["face_properties"] = props
        if dropped:
            _warn(f"{path}: PLY face list properties {dropped} are not kept")
    elif face:
        extras = [k for k in face if k not in ("vertex_indices", "vertex_index")]
        if extras:
            _warn(
                f"{path}: polygons were triangulated ({raw['face'].get('length')} PLY faces -> "
                f"{m} triangles), so per-face properties {extras} are not kept"
            )
    return Mesh(mesh.vertices, mesh.faces, dataclasses.replace(mesh.attributes, **changes))


def _ply_colors(columns: Mapping[str, np.ndarray]) -> np.ndarray | None:
    for names in (
        ("red", "green", "blue"),
        ("r", "g", "b"),
        ("diffuse_red", "diffuse_green", "diffuse_blue"),
    ):
        if all(k in columns for k in names):
            rgb = [columns[k] for k in names]
            alpha = columns.get("alpha", columns.get("a", columns.get("diffuse_alpha")))
            stacked = np.column_stack(rgb + ([alpha] if alpha is not None else []))
            if stacked.dtype.kind == "f" and stacked.size and stacked.max() > 1.0:
                stacked = np.clip(np.round(stacked), 0, 255).astype(np.uint8)
            return _as_colors(stacked, len(stacked), "PLY colours")
    return None


def _ply_extras(
    columns: Mapping[str, np.ndarray], reserved: frozenset[str]
) -> tuple[dict[str, np.ndarray], list[str]]:
    color_names = {"r", "g", "b", "a"} | {f"diffuse_{c}" for c in ("red", "green", "blue", "alpha")}
    props, dropped = {}, []
    for name, value in columns.items():
        if name in reserved or name in color_names:
            continue
        if value.ndim == 1 and value.dtype in _PLY_TYPES:
            props[name] = value
        else:
            dropped.append(name)
    return props, dropped


def _corner_uv_to_vertex(texcoord: np.ndarray, faces: np.ndarray, n: int) -> np.ndarray | None:
    """(m, 6) per-corner UVs -> (n, 2) per-vertex UVs, or None where a vertex has several."""
    if texcoord.shape != (len(faces), 6):
        return None
    corners = texcoord.reshape(-1, 2)
    index = faces.reshape(-1)
    uv = np.zeros((n, 2))
    uv[index] = corners
    return uv if np.array_equal(uv[index], corners) else None


def _obj_lines(data: bytes, key: bytes) -> list[list[bytes]]:
    """The whitespace-split fields of every ``key`` line (``v``, ``vt``, ``vn``, ``f``)."""
    pattern = rb"^[ \t]*" + key + rb"[ \t]+([^\n\r#]*)"
    return [line.split() for line in re.findall(pattern, data, re.MULTILINE)]


def _obj_table(rows: list[list[bytes]], width: int, what: str) -> np.ndarray:
    if not rows:
        return np.zeros((0, width))
    if min(len(r) for r in rows) < width:
        raise MeshError(f"an OBJ '{what}' line has fewer than {width} numbers")
    try:
        return np.array([r[:width] for r in rows], dtype=np.float64)
    except ValueError as exc:
        raise MeshError(f"bad number on an OBJ '{what}' line: {_one_line(exc)}") from None


def _per_vertex(vertex: np.ndarray, other: np.ndarray, n: int) -> tuple[np.ndarray, int, int]:
    """First ``other`` index used with each vertex (-1 if none), number of seam vertices."""
    keep = other >= 0
    vertex, other = vertex[keep], other[keep]
    chosen = np.full(n, -1, dtype=np.int64)
    if len(vertex) == 0:
        return chosen, 0, 0
    unique, first = np.unique(vertex, return_index=True)
    chosen[unique] = other[first]
    pairs = len(np.unique(np.column_stack([vertex, other]), axis=0))
    return chosen, pairs - len(unique), len(unique)


def _check_obj(mesh: Mesh, path: Path) -> Mesh:
    """Make an OBJ mesh match the file where trimesh's reader did not keep it exactly.

    For faces without ``vt``/``vn`` indices trimesh (``maintain_order=True``) keeps every
    vertex in order; we only verify the count. With ``vt``/``vn`` indices trimesh drops
    unreferenced trailing vertices, drops every UV/normal when an earlier vertex is
    unreferenced, and picks a median index at seams; there the vertices, UVs, normals and
    colours are rebuilt from the file's own ``v``/``vt``/``vn`` lines (faces and materials
    still come from trimesh), with the first ``vt``/``vn`` a vertex is used with at seams.
    """
    data = path.read_bytes()
    faces_lines = _obj_lines(data, b"f")
    if not any(b"/" in token for line in faces_lines for token in line):
        count = len(re.findall(rb"^[ \t]*v[ \t]", data, re.MULTILINE))
        if count != mesh.n_vertices:  # not expected: trimesh keeps all of them here
            _warn(f"{path}: the file has {count} vertices but trimesh read {mesh.n_vertices}")
        return mesh
    v_rows = _obj_lines(data, b"v")
    vertices = _obj_table(v_rows, 3, "v")
    n = len(vertices)
    head = min(n, mesh.n_vertices)
    if n < mesh.n_vertices or not np.array_equal(vertices[:head], mesh.vertices[:head]):
        _warn(f"{path}: trimesh's OBJ vertices differ from the file's 'v' lines; kept trimesh's")
        return mesh
    tokens = [token.split(b"/") for line in faces_lines for token in line]
    try:
        index = np.array(
            [
                [
                    int(t[0]),
                    int(t[1]) if len(t) > 1 and t[1] else 0,
                    int(t[2]) if len(t) > 2 and t[2] else 0,
                ]
                for t in tokens
            ],
            dtype=np.int64,
        )
    except ValueError as exc:
        raise MeshError(f"bad index on an OBJ 'f' line: {_one_line(exc)}") from None
    uv_table = _obj_table(_obj_lines(data, b"vt"), 2, "vt")
    vn_table = _obj_table(_obj_lines(data, b"vn"), 3, "vn")
    counts = (n, len(uv_table), len(vn_table))
    has = [np.ones(len(tokens), bool)]
    has += [np.array([len(t) > c and bool(t[c]) for t in tokens], bool) for c in (1, 2)]
    for column in range(3):  # OBJ: 1-based, negative = relative to the end (as trimesh does)
        col = index[:, column]
        col[col > 0] -= 1
        col[col < 0] += counts[column]
        if ((col < 0) | (col >= counts[column]))[has[column]].any():
            raise MeshError(
                f"an OBJ face index is out of range of its {('v', 'vt', 'vn')[column]} list"
            )
    changes: dict[str, Any] = {}
    seams = 0
    for column, table, name in ((1, uv_table, "uv"), (2, vn_table, "vertex_normals")):
        other = np.where(has[column], index[:, column], -1)
        chosen, seam, used = _per_vertex(index[:, 0], other, n)
        seams = max(seams, seam)
        mask = has[column]
        if used and len(table) == n and np.array_equal(index[mask, column], index[mask, 0]):
            changes[name] = table  # one vt/vn per v, same numbering: unreferenced ones too
        elif used:
            values = np.zeros((n, table.shape[1]))  # zero where no face gives one
            values[chosen >= 0] = table[chosen[chosen >= 0]]
            changes[name] = values
    if min(len(r) for r in v_rows) >= 6:
        changes["vertex_colors"] = np.array([r[3:6] for r in v_rows], dtype=np.float64)
    if seams:
        _warn(
            f"{path}: {_count(seams, 'vertex', 'vertices')} used with several vt/vn indices "
            "(seams); kept the first UV/normal each is used with"
        )
    if n != mesh.n_vertices:  # trimesh's per-vertex arrays are too short: drop what we lack
        for name in ("vertex_colors", "uv", "vertex_normals"):
            changes.setdefault(name, None)
    return Mesh(vertices, mesh.faces, dataclasses.replace(mesh.attributes, **changes))


# --------------------------------------------------------------------------------------------
# saving


def save_mesh(
    mesh: Mesh,
    path: str | os.PathLike[str],
    overwrite: bool = False,
    *,
    ply_encoding: str | None = None,
) -> None:
    """Write ``mesh`` to ``path`` in the format its extension names, atomically.

    The file is first written in full to a temporary file in the same directory, flushed and
    fsynced, then renamed onto ``path``; on any error the temporary file is removed and
    ``path`` is untouched, so no partial file is ever left. Vertex order and faces are written
    unchanged. Coordinates go out at full float64 precision where the format allows (OBJ/OFF
    text with 17 significant digits, PLY ``double`` in ASCII and binary alike); STL and GLB
    are float32 by specification. Normals are written where the mesh has them; if
    ``mesh.attributes.recompute_normals`` is set (after :meth:`Mesh.with_vertices`) they are
    computed from the current vertices (trimesh's angle-weighted vertex normals). Attributes
    the format cannot hold are dropped with a :class:`MeshIOWarning` (see the module table).

    An OBJ with a material also gets ``<stem>.mtl`` (and its texture image) next to it, under
    the same no-overwrite and atomic rules.

    Args:
        mesh: the mesh to write.
        path: target file; extension one of :data:`FORMATS` (case-insensitive).
        overwrite: replace an existing file; otherwise refuse.
        ply_encoding: for PLY, ``"binary"`` (little endian) or ``"ascii"``; by default the
            source's encoding if the mesh came from an ASCII PLY, else binary.

    Raises:
        FileExistsError: ``path`` (or a companion file) exists and ``overwrite`` is False.
        MeshError: unsupported extension, bad ``ply_encoding``, or missing parent directory.
        OSError: the write itself failed (no file is left behind).
    """
    if not isinstance(mesh, Mesh):
        raise TypeError(f"save_mesh needs a Mesh, got {type(mesh).__name__}")
    path = Path(path)
    fmt = _format_of(path)
    if not path.parent.is_dir():
        raise MeshError(f"{path}: directory {path.parent} does not exist")
    if path.is_dir():
        raise MeshError(f"{path}: is a directory")
    if not overwrite and path.exists():
        raise FileExistsError(f"{path}: file exists (pass overwrite=True to replace it)")

    normals = mesh.attributes.vertex_normals
    if mesh.attributes.recompute_normals:
        normals = _vertex_normals(mesh.vertices, mesh.faces)
    if fmt == "ply":
        encoding = ply_encoding
        if encoding is None:
            encoding = "ascii" if mesh.attributes.ply_encoding == "ascii" else "binary"
        if encoding not in ("ascii", "binary"):
            raise MeshError(f"{path}: ply_encoding must be 'ascii' or 'binary', got {encoding!r}")
        files = {path: _ply_bytes(mesh, normals, encoding == "ascii")}
    elif fmt == "obj":
        files = _obj_files(mesh, normals, path)
    elif fmt == "off":
        _warn_dropped(mesh, path, "OFF", keeps=())
        files = {path: _off_bytes(mesh)}
    elif fmt == "stl":
        _warn_dropped(mesh, path, "STL", keeps=())
        files = {path: _stl_bytes(mesh)}
    else:
        files = {path: _glb_bytes(mesh, normals, path)}

    if not overwrite:
        for target in files:
            if target.exists():
                raise FileExistsError(f"{target}: file exists (pass overwrite=True to replace it)")
    written: list[Path] = []
    try:
        # companions (.mtl, texture) first, the mesh file last
        for target in sorted(files, key=lambda p: p == path):
            existed = target.exists()
            _atomic_write(target, files[target], overwrite)
            if not existed:
                written.append(target)
    except BaseException:
        for target in written:
            if target != path:
                target.unlink(missing_ok=True)
        raise


def _warn_dropped(mesh: Mesh, path: Path, fmt: str, keeps: tuple[str, ...]) -> None:
    attrs = mesh.attributes
    present = {
        "vertex normals": attrs.vertex_normals is not None or attrs.recompute_normals,
        "vertex colours": attrs.vertex_colors is not None,
        "face colours": attrs.face_colors is not None,
        "UVs": attrs.uv is not None,
        "material": attrs.material is not None,
        "extra PLY properties": bool(attrs.vertex_properties or attrs.face_properties),
    }
    dropped = [name for name, there in present.items() if there and name not in keeps]
    if fmt == "STL":
        unused = mesh.n_vertices - len(np.unique(mesh.faces))
        if unused:
            dropped.append(f"{unused} unreferenced vertices")
    if dropped:
        _warn(f"{path}: {fmt} cannot store {', '.join(dropped)}; not written")


def _vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(n, 3) unit vertex normals of the current surface (zero at unreferenced vertices)."""
    return np.array(trimesh.Trimesh(vertices, faces, process=False).vertex_normals, np.float64)


def _text_rows(prefix: str, formats: list[str], columns: list[np.ndarray]) -> str:
    """One line per row: ``prefix`` then the columns, each a (k,) or (k, c) array, formatted."""
    if not columns:
        return ""
    count = len(columns[0])
    blocks = [c.reshape(count, -1) for c in columns]
    line = prefix + " ".join(
        " ".join([fmt] * block.shape[1]) for fmt, block in zip(formats, blocks, strict=True)
    )
    if len({b.dtype.kind for b in blocks}) == 1:
        values = np.concatenate(blocks, axis=1).ravel().tolist()
    else:
        table = np.empty((count, sum(b.shape[1] for b in blocks)), dtype=object)
        start = 0
        for block in blocks:
            table[:, start : start + block.shape[1]] = block.tolist()
            start += block.shape[1]
        values = table.ravel().tolist()
    return ((line + "\n") * count) % tuple(values)


_F64 = "%.17g"


def _obj_files(mesh: Mesh, normals: np.ndarray | None, path: Path) -> dict[Path, bytes]:
    attrs = mesh.attributes
    _warn_dropped(mesh, path, "OBJ", keeps=("vertex normals", "vertex colours", "UVs", "material"))
    files: dict[Path, bytes] = {}
    head = ["# written by jaxmark"]
    material_name = None
    if attrs.material is not None:
        try:
            material = attrs.material
            if hasattr(material, "to_simple"):
                material = material.to_simple()
            material_name = re.sub(r"\s+", "_", path.stem) + "_material"
            data, _ = material.to_obj(name=material_name)
        except Exception as exc:
            _warn(f"{path}: material not written ({_one_line(exc)})")
            material_name = None
        else:
            for name, blob in data.items():
                if name.lower().endswith(".mtl"):
                    files[path.with_name(path.stem + ".mtl")] = blob
                else:
                    files[path.with_name(name)] = blob
            head.append(f"mtllib {path.stem}.mtl")
    vertex_columns = [mesh.vertices]
    vertex_formats = [_F64]
    if attrs.vertex_colors is not None:
        if (attrs.vertex_colors[:, 3] != 255).any():
            _warn(f"{path}: OBJ stores RGB vertex colours only; alpha not written")
        vertex_columns.append(attrs.vertex_colors[:, :3] / 255.0)
        vertex_formats.append("%.9g")
    parts = ["\n".join(head) + "\n", _text_rows("v ", vertex_formats, vertex_columns)]
    if attrs.uv is not None:
        parts.append(_text_rows("vt ", [_F64], [attrs.uv]))
    if normals is not None:
        parts.append(_text_rows("vn ", [_F64], [normals]))
    if material_name is not None:
        parts.append(f"usemtl {material_name}\n")
    corner = "%d"
    if attrs.uv is not None and normals is not None:
        corner = "%d/%d/%d"
    elif attrs.uv is not None:
        corner = "%d/%d"
    elif normals is not None:
        corner = "%d//%d"
    face_index = np.repeat(mesh.faces + 1, corner.count("%d"), axis=1)
    parts.append(_obj_face_rows(face_index, corner))
    files[path] = "".join(parts).encode("ascii")
    return files


def _obj_face_rows(face_index: np.ndarray, corner: str) -> str:
    line = "f " + " ".join([corner] * 3) + "\n"
    return (line * len(face_index)) % tuple(face_index.ravel().tolist())


def _off_bytes(mesh: Mesh) -> bytes:
    text = (
        f"OFF\n{mesh.n_vertices} {mesh.n_faces} 0\n"
        + _text_rows("", [_F64], [mesh.vertices])
        + _text_rows("3 ", ["%d"], [mesh.faces])
    )
    return text.encode("ascii")


def _ply_bytes(mesh: Mesh, normals: np.ndarray | None, ascii_: bool) -> bytes:
    attrs = mesh.attributes
    if attrs.material is not None:
        _warn("PLY output does not store materials; material not written")
    vertex: list[tuple[str, np.ndarray]] = [
        ("x", mesh.vertices[:, 0]),
        ("y", mesh.vertices[:, 1]),
        ("z", mesh.vertices[:, 2]),
    ]
    if normals is not None:
        vertex += [(k, normals[:, i]) for i, k in enumerate(("nx", "ny", "nz"))]
    if attrs.vertex_colors is not None:
        vertex += [
            (k, attrs.vertex_colors[:, i]) for i, k in enumerate(("red", "green", "blue", "alpha"))
        ]
    if attrs.uv is not None:
        vertex += [("texture_u", attrs.uv[:, 0]), ("texture_v", attrs.uv[:, 1])]
    vertex += list(attrs.vertex_properties.items())
    face: list[tuple[str, np.ndarray]] = []
    if attrs.face_colors is not None:
        face += [
            (k, attrs.face_colors[:, i]) for i, k in enumerate(("red", "green", "blue", "alpha"))
        ]
    face += list(attrs.face_properties.items())

    header = [
        "ply",
        f"format {'ascii' if ascii_ else 'binary_little_endian'} 1.0",
        "comment written by jaxmark",
        f"element vertex {mesh.n_vertices}",
        *(f"property {_PLY_TYPES[a.dtype]} {name}" for name, a in vertex),
        f"element face {mesh.n_faces}",
        "property list uchar int vertex_indices",
        *(f"property {_PLY_TYPES[a.dtype]} {name}" for name, a in face),
        "end_header",
    ]
    if mesh.n_vertices >= 2**31:
        raise MeshError("PLY output stores indices as int32: too many vertices")
    out = io.BytesIO()
    out.write(("\n".join(header) + "\n").encode("ascii"))
    if ascii_:
        fmt = {"f": {4: "%.9g", 8: _F64}, "i": "%d", "u": "%d"}

        def formats(columns: list[tuple[str, np.ndarray]]) -> list[str]:
            return [fmt["f"][a.dtype.itemsize] if a.dtype.kind == "f" else "%d" for _, a in columns]

        out.write(_text_rows("", formats(vertex), [a for _, a in vertex]).encode("ascii"))
        face_columns = [mesh.faces] + [a for _, a in face]
        face_formats = ["%d"] + formats(face)
        out.write(_text_rows("3 ", face_formats, face_columns).encode("ascii"))
    else:
        table = np.empty(mesh.n_vertices, dtype=[(k, a.dtype.newbyteorder("<")) for k, a in vertex])
        for name, array in vertex:
            table[name] = array
        out.write(table.tobytes())
        face_dtype = [("count", "u1"), ("indices", "<i4", (3,))]
        face_dtype += [(k, a.dtype.newbyteorder("<")) for k, a in face]
        faces = np.empty(mesh.n_faces, dtype=face_dtype)
        faces["count"] = 3
        faces["indices"] = mesh.faces
        for name, array in face:
            faces[name] = array
        out.write(faces.tobytes())
    return out.getvalue()


def _stl_bytes(mesh: Mesh) -> bytes:
    tmesh = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False)
    return tmesh.export(file_type="stl")


def _glb_bytes(mesh: Mesh, normals: np.ndarray | None, path: Path) -> bytes:
    attrs = mesh.attributes
    _warn_dropped(mesh, path, "GLB", keeps=("vertex normals", "vertex colours", "UVs", "material"))
    tmesh = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False, vertex_normals=normals)
    if attrs.uv is not None or attrs.material is not None:
        visual = trimesh.visual.TextureVisuals(
            uv=attrs.uv, material=_material_or_blank(attrs.material)
        )
        if attrs.vertex_colors is not None:
            visual.vertex_attributes["color"] = np.asarray(attrs.vertex_colors)
        tmesh.visual = visual
    elif attrs.vertex_colors is not None:
        tmesh.visual = trimesh.visual.ColorVisuals(
            tmesh, vertex_colors=np.asarray(attrs.vertex_colors)
        )
    return tmesh.export(file_type="glb", include_normals=normals is not None)


def _atomic_write(target: Path, data: bytes, overwrite: bool) -> None:
    """Write ``data`` to ``target`` via a fsynced temporary file in the same directory.

    With ``overwrite`` False the final step is a hard link, which fails if ``target`` appeared
    meanwhile (no race); where links are not supported it falls back to check-then-rename.
    """
    directory = target.parent
    fd, temp_name = tempfile.mkstemp(dir=directory, prefix=f".{target.name}.", suffix=".tmp")
    temp = Path(temp_name)
    try:
        with os.fdopen(fd, "wb") as handle:
            umask = os.umask(0)
            os.umask(umask)
            os.fchmod(handle.fileno(), 0o666 & ~umask)  # mkstemp makes it 0600
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        if overwrite:
            os.replace(temp, target)
        else:
            try:
                os.link(temp, target)
            except FileExistsError:
                raise FileExistsError(
                    f"{target}: file exists (pass overwrite=True to replace it)"
                ) from None
            except OSError:  # no hard links on this file system
                if target.exists():
                    raise FileExistsError(
                        f"{target}: file exists (pass overwrite=True to replace it)"
                    ) from None
                os.replace(temp, target)
            else:
                temp.unlink()
        _fsync_directory(directory)
    except BaseException:
        temp.unlink(missing_ok=True)
        raise


def _fsync_directory(directory: Path) -> None:
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)
