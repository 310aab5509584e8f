"""Writing a :class:`~jaxmark.mesh.mesh_type.Mesh` to OBJ, PLY, OFF, STL or GLB: :func:`save_mesh`.

Coordinates go out at full float64 precision where the format allows, and every
attribute the format can hold is written; the rest is dropped with a
:class:`~jaxmark.mesh.errors.MeshIOWarning`. Files are written atomically
(:mod:`.atomic`), so an interrupted save never leaves a partial file.
"""

from __future__ import annotations

import io
import os
import re
from pathlib import Path

import numpy as np

# trimesh (0.7 s to import) is imported by the functions that use it, so that
# importing the Mesh type or the scheme does not load it.
from jaxmark.mesh.atomic import atomic_write
from jaxmark.mesh.errors import MeshError, one_line, warn_io
from jaxmark.mesh.formats import PLY_TYPES, format_of, material_or_blank
from jaxmark.mesh.mesh_type import Mesh

__all__ = ["save_mesh"]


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
    the format cannot hold are dropped with a :class:`MeshIOWarning` (see the table in
    :mod:`jaxmark.mesh.io`).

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
    fmt = format_of(path)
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
            atomic_write(target, files[target], overwrite)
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
        warn_io(f"{path}: {fmt} cannot store {', '.join(dropped)}; not written")


def _vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(n, 3) unit vertex normals of the current surface (zero at unreferenced vertices)."""
    import trimesh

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
            warn_io(f"{path}: material not written ({one_line(exc)})")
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
            warn_io(f"{path}: OBJ stores RGB vertex colours only; alpha not written")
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
        warn_io("PLY output does not store materials; material not written")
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
        *(f"property {PLY_TYPES[a.dtype]} {name}" for name, a in vertex),
        f"element face {mesh.n_faces}",
        "property list uchar int vertex_indices",
        *(f"property {PLY_TYPES[a.dtype]} {name}" for name, a in face),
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
    import trimesh

    tmesh = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False)
    return tmesh.export(file_type="stl")


def _glb_bytes(mesh: Mesh, normals: np.ndarray | None, path: Path) -> bytes:
    import trimesh

    attrs = mesh.attributes
    _warn_dropped(mesh, path, "GLB", keeps=("vertex normals", "vertex colours", "UVs", "material"))
    tmesh = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False, vertex_normals=normals)
    if attrs.uv is not None or attrs.material is not None:
        visual = trimesh.visual.TextureVisuals(
            uv=attrs.uv, material=material_or_blank(attrs.material)
        )
        if attrs.vertex_colors is not None:
            visual.vertex_attributes["color"] = np.asarray(attrs.vertex_colors)
        tmesh.visual = visual
    elif attrs.vertex_colors is not None:
        tmesh.visual = trimesh.visual.ColorVisuals(
            tmesh, vertex_colors=np.asarray(attrs.vertex_colors)
        )
    return tmesh.export(file_type="glb", include_normals=normals is not None)
