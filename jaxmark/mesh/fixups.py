"""Where trimesh's PLY and OBJ readers lose what a file holds, restore it from the file.

PLY: exact colours, UVs, normals and extra scalar properties from the raw elements.
OBJ: with ``vt``/``vn`` indices trimesh drops trailing unreferenced vertices and picks a
median index at seams, so the vertices, UVs, normals and colours are rebuilt from the
file's own ``v``/``vt``/``vn`` lines. The watermark depends on the vertex order, and a
round trip must not change it.
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from jaxmark.mesh.errors import MeshError, count_phrase, one_line, warn_io
from jaxmark.mesh.formats import PLY_FACE_RESERVED, PLY_TYPES, PLY_UV_NAMES, PLY_VERTEX_RESERVED
from jaxmark.mesh.mesh_type import Mesh, as_colors

__all__ = ["check_obj", "with_ply_attributes"]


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


def with_ply_attributes(mesh: Mesh, tmesh: Any, path: Path) -> Mesh:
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
        for u, v in PLY_UV_NAMES:
            if u in vertex and v in vertex:
                changes["uv"] = np.column_stack([vertex[u], vertex[v]]).astype(np.float64)
                break
        props, dropped = _ply_extras(vertex, PLY_VERTEX_RESERVED)
        changes["vertex_properties"] = props
        if dropped:
            warn_io(f"{path}: PLY vertex list properties {dropped} are not kept")
    if face and all(len(v) == m for v in face.values()):
        colors = _ply_colors(face)
        if colors is not None:
            changes["face_colors"] = colors
        if "texcoord" in face and "uv" not in changes:
            uv = _corner_uv_to_vertex(np.asarray(face["texcoord"], np.float64), mesh.faces, n)
            if uv is None:
                warn_io(f"{path}: per-corner PLY texcoords differ at shared vertices: UVs dropped")
            else:
                changes["uv"] = uv
        props, dropped = _ply_extras(face, PLY_FACE_RESERVED)
        changes["face_properties"] = props
        if dropped:
            warn_io(f"{path}: PLY face list properties {dropped} are not kept")
    elif face:
        extras = [k for k in face if k not in ("vertex_indices", "vertex_index")]
        if extras:
            warn_io(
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
            return as_colors(stacked, len(stacked), "PLY colours")
    return None


def _ply_extras(
    columns: Mapping[str, np.ndarray], reserved: frozenset[str]
) -> tuple[dict[str, np.ndarray], list[str]]:
    color_names = {"r", "g", "b", "a"} | {f"diffuse_{c}" for c in ("red", "green", "blue", "alpha")}
    props, dropped = {}, []
    for name, value in columns.items():
        if name in reserved or name in color_names:
            continue
        if value.ndim == 1 and value.dtype in PLY_TYPES:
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
        raise MeshError(f"bad number on an OBJ '{what}' line: {one_line(exc)}") from None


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


def check_obj(mesh: Mesh, path: Path) -> Mesh:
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
            warn_io(f"{path}: the file has {count} vertices but trimesh read {mesh.n_vertices}")
        return mesh
    v_rows = _obj_lines(data, b"v")
    vertices = _obj_table(v_rows, 3, "v")
    n = len(vertices)
    head = min(n, mesh.n_vertices)
    if n < mesh.n_vertices or not np.array_equal(vertices[:head], mesh.vertices[:head]):
        warn_io(f"{path}: trimesh's OBJ vertices differ from the file's 'v' lines; kept trimesh's")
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
        raise MeshError(f"bad index on an OBJ 'f' line: {one_line(exc)}") from None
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
        warn_io(
            f"{path}: {count_phrase(seams, 'vertex', 'vertices')} used with several vt/vn indices "
            "(seams); kept the first UV/normal each is used with"
        )
    if n != mesh.n_vertices:  # trimesh's per-vertex arrays are too short: drop what we lack
        for name in ("vertex_colors", "uv", "vertex_normals"):
            changes.setdefault(name, None)
    return Mesh(vertices, mesh.faces, dataclasses.replace(mesh.attributes, **changes))
