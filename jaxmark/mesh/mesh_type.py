"""The :class:`Mesh` container: an immutable, validated triangle mesh and its attributes.

A :class:`Mesh` is a pair of read-only arrays, ``vertices`` (n, 3) float64 and ``faces``
(m, 3) int64, checked on construction, plus :class:`MeshAttributes`: whatever else the
file carried (normals, colours, UVs, material, extra PLY properties, source format), so
that a mesh can be written back with all of it.
"""

from __future__ import annotations

import dataclasses
import re
import types
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from jaxmark.mesh.errors import MeshError, count_phrase
from jaxmark.mesh.formats import FORMATS, PLY_FACE_RESERVED, PLY_TYPES, PLY_VERTEX_RESERVED

__all__ = ["Mesh", "MeshAttributes", "as_colors"]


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


def as_colors(value: Any, count: int, name: str) -> np.ndarray:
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
            put("vertex_colors", _frozen(as_colors(self.vertex_colors, count, "vertex_colors")))
        if self.face_colors is not None:
            count = np.shape(self.face_colors)[0] if np.ndim(self.face_colors) else -1
            put("face_colors", _frozen(as_colors(self.face_colors, count, "face_colors")))
        if self.uv is not None:
            uv = _as_array(self.uv, np.float64, "uv")
            if uv.ndim != 2 or uv.shape[1] != 2:
                raise MeshError(f"uv must have shape (n, 2), got {uv.shape}")
            if not np.all(np.isfinite(uv)):
                raise MeshError("uv contain NaN or Inf")
            put("uv", _frozen(uv))
        put("recompute_normals", bool(self.recompute_normals))
        for kind, reserved in (("vertex", PLY_VERTEX_RESERVED), ("face", PLY_FACE_RESERVED)):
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
                if array.dtype not in PLY_TYPES:
                    raise MeshError(
                        f"{kind} property {name!r} has dtype {array.dtype}; PLY allows "
                        + ", ".join(d.name for d in PLY_TYPES)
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
                f"{count_phrase(len(bad), 'vertex', 'vertices')} with NaN or Inf coordinates "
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
                f"{count_phrase(int(repeated.sum()), 'degenerate face')} repeating a vertex "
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
