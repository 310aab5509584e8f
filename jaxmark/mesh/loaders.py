"""Reading a mesh file into a :class:`~jaxmark.mesh.mesh_type.Mesh`: :func:`load_mesh`.

Loading goes through trimesh with ``process=False, maintain_order=True``, so the file's
vertices are kept in the file's order and nothing is merged or removed; a scene is
accepted only where its geometries share one vertex array. What trimesh's readers lose
is restored from the file by :mod:`.fixups`. The module docstring of
:mod:`jaxmark.mesh.io` says what each format keeps.
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path
from typing import Any

import numpy as np

# trimesh (0.7 s to import) is imported by the functions that use it, so that
# importing the Mesh type or the scheme does not load it.
from jaxmark.mesh.errors import MeshError, one_line, warn_io
from jaxmark.mesh.fixups import check_obj, with_ply_attributes
from jaxmark.mesh.formats import format_of, is_placeholder_material, material_or_blank
from jaxmark.mesh.mesh_type import Mesh, MeshAttributes

__all__ = ["load_mesh"]


def load_mesh(path: str | os.PathLike[str]) -> Mesh:
    """Load a triangle mesh from an OBJ, PLY, OFF, STL or GLB file.

    The file's vertices come back in the file's order, unreferenced ones included (read with
    trimesh ``process=False, maintain_order=True``); quads and larger polygons are triangulated
    by trimesh. See :mod:`jaxmark.mesh.io` for what each format keeps, how scenes are handled,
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
    import trimesh

    path = Path(path)
    if not path.exists():
        raise MeshError(f"{path}: no such file")
    if not path.is_file():
        raise MeshError(f"{path}: not a regular file")
    fmt = format_of(path)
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
                f"(trimesh: {one_line(exc)}; 0-based)"
            ) from exc
        raise MeshError(f"{path}: cannot read as {fmt.upper()}: {one_line(exc)}") from exc

    try:
        tmesh, transform = _single_geometry(scene, path, fmt)
        mesh = _mesh_from_trimesh(tmesh, transform, fmt)
        if fmt == "ply":
            mesh = with_ply_attributes(mesh, tmesh, path)
        elif fmt == "obj":
            mesh = check_obj(mesh, path)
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
    import trimesh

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
    warn_io(
        f"{path}: {len(meshes)} face groups (materials/groups/objects) sharing one vertex "
        "array were merged; face order follows trimesh's grouping, per-group materials "
        "other than the first are dropped"
    )
    return _merge_groups([g for g, _ in meshes]), transform


def _merge_groups(groups: list[Any]) -> Any:
    """One trimesh.Trimesh from face groups over the same vertices (OBJ split by material)."""
    import trimesh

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
        if material is None and not is_placeholder_material(getattr(g.visual, "material", None)):
            material = g.visual.material
    merged = trimesh.Trimesh(
        np.asarray(first.vertices), faces, process=False, vertex_normals=normals
    )
    if uv is not None or material is not None:
        merged.visual = trimesh.visual.TextureVisuals(uv=uv, material=material_or_blank(material))
    elif getattr(first.visual, "kind", None) == "vertex":
        merged.visual = trimesh.visual.ColorVisuals(
            merged, vertex_colors=first.visual.vertex_colors
        )
    return merged


def _mesh_from_trimesh(tmesh: Any, transform: np.ndarray, fmt: str) -> Mesh:
    import trimesh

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
        if not is_placeholder_material(getattr(visual, "material", None)):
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
