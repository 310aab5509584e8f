"""Tests for jaxmark.mesh.io (and the modules it re-exports): the Mesh container, load_mesh and
save_mesh.

Every test mesh is built here (trimesh.creation or hand-written text); only
test_reference_meshes reads ../shared/meshes/ and it skips where that folder is absent.
"""

from __future__ import annotations

import dataclasses
import os
import re
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
import trimesh

from jaxmark.mesh import atomic, writers
from jaxmark.mesh.errors import MeshError, MeshIOWarning
from jaxmark.mesh.formats import FORMATS
from jaxmark.mesh.loaders import load_mesh
from jaxmark.mesh.mesh_type import Mesh, MeshAttributes
from jaxmark.mesh.writers import save_mesh

SHARED_MESHES = Path(__file__).resolve().parents[2] / ".." / "shared" / "meshes"


# ------------------------------------------------------------------------------------------
# helpers


def scrambled_sphere(seed: int = 0, scale: float = 1e-3, unreferenced: int = 2) -> Mesh:
    """An icosphere with vertices in random (not face) order, small awkward coordinates
    and ``unreferenced`` extra vertices (one in the middle of the list, the rest at the end)."""
    rng = np.random.default_rng(seed)
    sphere = trimesh.creation.icosphere(subdivisions=2)
    perm = rng.permutation(len(sphere.vertices))
    vertices = sphere.vertices[perm] * scale + np.array([0.0371234, -0.1, 1e-7])
    faces = np.argsort(perm)[sphere.faces]
    vertices = vertices * (1 + 1e-9 * rng.standard_normal(vertices.shape))  # full 53-bit noise
    extra = rng.standard_normal((unreferenced, 3))
    if unreferenced:
        middle = len(vertices) // 2  # insert one in the middle: shift later indices
        vertices = np.vstack([vertices[:middle], extra[:1], vertices[middle:], extra[1:]])
        faces = np.where(faces >= middle, faces + 1, faces)
    return Mesh(vertices, faces)


def decorated(mesh: Mesh, seed: int = 1, alpha: bool = True, **extra) -> Mesh:
    """``mesh`` with random UVs and vertex colours (and whatever attributes ``extra`` sets)."""
    rng = np.random.default_rng(seed)
    colors = rng.integers(0, 256, (mesh.n_vertices, 4)).astype(np.uint8)
    if not alpha:
        colors[:, 3] = 255
    attributes = MeshAttributes(uv=rng.random((mesh.n_vertices, 2)), vertex_colors=colors, **extra)
    return Mesh(mesh.vertices, mesh.faces, attributes)


def write(path: Path, text: str | bytes) -> Path:
    path.write_bytes(text.encode() if isinstance(text, str) else text)
    return path


def load_quiet(path: Path) -> Mesh:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MeshIOWarning)
        return load_mesh(path)


def save_quiet(mesh: Mesh, path: Path, **kwargs) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MeshIOWarning)
        save_mesh(mesh, path, **kwargs)


def one_line_error(excinfo: pytest.ExceptionInfo, path: Path, *words: str) -> None:
    message = str(excinfo.value)
    assert "\n" not in message
    assert str(path) in message
    for word in words:
        assert word.lower() in message.lower(), message


PLY_HEADER = "ply\nformat ascii 1.0\nelement vertex {n}\nproperty float x\nproperty float y\n"
PLY_HEADER += "property float z\n"


# ------------------------------------------------------------------------------------------
# the Mesh container


def test_mesh_converts_copies_and_freezes():
    vertices = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [5, 5, 5]]
    faces = np.array([[0, 1, 2]], dtype=np.int32)
    mesh = Mesh(vertices, faces)
    assert mesh.vertices.dtype == np.float64 and mesh.vertices.shape == (4, 3)
    assert mesh.faces.dtype == np.int64 and mesh.faces.shape == (1, 3)
    assert (mesh.n_vertices, mesh.n_faces) == (4, 1)
    assert not mesh.vertices.flags.writeable and not mesh.faces.flags.writeable
    with pytest.raises(ValueError):
        mesh.vertices[0, 0] = 1.0
    faces[0, 0] = 3  # the caller's array is copied, not frozen or shared
    assert faces.flags.writeable and mesh.faces[0, 0] == 0
    with pytest.raises(dataclasses.FrozenInstanceError):
        mesh.vertices = np.zeros((4, 3))
    assert "n_vertices=4" in repr(mesh)


def test_attributes_are_converted_and_frozen():
    mesh = decorated(scrambled_sphere(), vertex_properties={"quality": np.arange(164.0)})
    attrs = mesh.attributes
    assert attrs.uv.dtype == np.float64 and attrs.vertex_colors.dtype == np.uint8
    for array in (attrs.uv, attrs.vertex_colors, attrs.vertex_properties["quality"]):
        assert not array.flags.writeable
    with pytest.raises(TypeError):
        attrs.vertex_properties["new"] = np.zeros(164)
    rgb = MeshAttributes(vertex_colors=np.full((3, 3), 0.5))  # float RGB -> uint8 RGBA
    assert rgb.vertex_colors.tolist() == [[128, 128, 128, 255]] * 3


@pytest.mark.parametrize(
    ("vertices", "faces", "words"),
    [
        (np.zeros((4, 2)), [[0, 1, 2]], ["vertices", "(n, 3)"]),
        (np.eye(3), [[0, 1, 2, 0]], ["faces", "(m, 3)"]),
        (np.eye(3), np.zeros((0, 3), int), ["no faces"]),
        ([[0, 0, np.nan], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]], ["nan or inf", "vertex 0"]),
        ([[0, 0, 0], [np.inf, 0, 0], [0, 1, 0]], [[0, 1, 2]], ["nan or inf", "vertex 1"]),
        (np.eye(3), [[0, 1, 2], [0, 1, 3]], ["out of range", "face 1"]),
        (np.eye(3), [[0, 1, -1]], ["negative"]),
        (np.eye(3), [[0, 1, 2], [1, 1, 2]], ["degenerate", "face 1"]),
        (np.eye(3), [[0.0, 1.5, 2.0]], ["integers"]),
    ],
)
def test_mesh_validation(vertices, faces, words):
    with pytest.raises(MeshError) as excinfo:
        Mesh(vertices, faces)
    message = str(excinfo.value)
    assert "\n" not in message
    for word in words:
        assert word.lower() in message.lower(), message


def test_attribute_lengths_are_checked():
    with pytest.raises(MeshError, match="uv has 2 rows for 3 vertices"):
        Mesh(np.eye(3), [[0, 1, 2]], MeshAttributes(uv=np.zeros((2, 2))))
    with pytest.raises(MeshError, match="face property 'label'"):
        Mesh(np.eye(3), [[0, 1, 2]], MeshAttributes(face_properties={"label": np.arange(2)}))
    with pytest.raises(MeshError, match="dtype int64"):
        MeshAttributes(vertex_properties={"label": np.arange(3, dtype=np.int64)})
    with pytest.raises(MeshError, match="reserved"):
        MeshAttributes(vertex_properties={"red": np.arange(3, dtype=np.uint8)})


def test_with_vertices_keeps_faces_and_attributes_and_flags_normals():
    mesh = decorated(scrambled_sphere())
    normals = np.tile([0.0, 0.0, 1.0], (mesh.n_vertices, 1))
    mesh = Mesh(
        mesh.vertices, mesh.faces, dataclasses.replace(mesh.attributes, vertex_normals=normals)
    )
    moved = mesh.with_vertices(mesh.vertices * 2.0 + 1.0)
    assert np.array_equal(moved.faces, mesh.faces)
    assert np.array_equal(moved.vertices, mesh.vertices * 2.0 + 1.0)
    assert np.array_equal(moved.attributes.uv, mesh.attributes.uv)
    assert np.array_equal(moved.attributes.vertex_colors, mesh.attributes.vertex_colors)
    assert moved.attributes.vertex_normals is None and moved.attributes.recompute_normals
    assert not mesh.attributes.recompute_normals  # the original is untouched
    plain = scrambled_sphere().with_vertices(np.zeros((164, 3)) + 1)
    assert not plain.attributes.recompute_normals  # no normals to recompute
    with pytest.raises(MeshError, match=r"with_vertices needs shape \(164, 3\)"):
        mesh.with_vertices(np.zeros((163, 3)))
    with pytest.raises(MeshError, match="NaN or Inf"):
        mesh.with_vertices(np.full((164, 3), np.nan))


# ------------------------------------------------------------------------------------------
# loading


def test_obj_keeps_file_vertex_order_and_unreferenced_vertices(tmp_path):
    # vertex 1 is unreferenced (and so is the last one); faces list vertices out of order
    text = "v 0 0 0\nv 9 9 9\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 5 3 4\nf 1 4 3\nv 8 8 8\n"
    mesh = load_mesh(write(tmp_path / "order.obj", text))
    expected = [[0, 0, 0], [9, 9, 9], [1, 0, 0], [0, 1, 0], [0, 0, 1], [8, 8, 8]]
    assert mesh.vertices.tolist() == expected
    assert mesh.faces.tolist() == [[4, 2, 3], [0, 3, 2]]
    assert mesh.attributes.source_format == "obj"


def test_textured_obj_keeps_unreferenced_vertices_and_their_uvs(tmp_path):
    # trimesh alone drops the trailing vertex and (because of vertex 0) every UV
    text = "v 9 9 9\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 5 5 5\n"
    text += "vt .1 .1\nvt .2 .2\nvt .3 .3\nvt .4 .4\nvt .5 .5\nf 2/2 3/3 4/4\n"
    mesh = load_mesh(write(tmp_path / "tex.obj", text))
    assert mesh.n_vertices == 5 and mesh.faces.tolist() == [[1, 2, 3]]
    assert np.allclose(
        mesh.attributes.uv, [[0.1, 0.1], [0.2, 0.2], [0.3, 0.3], [0.4, 0.4], [0.5, 0.5]]
    )


def test_obj_uv_seam_warns_and_keeps_first_uv(tmp_path):
    text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nvt 1 1\nvt .5 .5\n"
    text += "f 1/1 2/2 3/3\nf 2/5 4/4 3/3\n"
    with pytest.warns(MeshIOWarning, match="seams"):
        mesh = load_mesh(write(tmp_path / "seam.obj", text))
    assert mesh.attributes.uv.tolist() == [[0, 0], [1, 0], [0, 1], [1, 1]]


def test_quads_are_triangulated(tmp_path):
    mesh = load_mesh(
        write(tmp_path / "quad.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 4 3\n")
    )
    assert mesh.n_faces == 2 and mesh.n_vertices == 4
    off = load_mesh(
        write(tmp_path / "quad.off", "OFF\n4 1 0\n0 0 0\n1 0 0\n0 1 0\n1 1 0\n4 0 1 3 2\n")
    )
    assert off.n_faces == 2


def test_obj_face_groups_sharing_vertices_are_merged(tmp_path):
    text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nusemtl a\nf 1 2 3\nusemtl b\nf 2 4 3\n"
    with pytest.warns(MeshIOWarning, match="merged"):
        mesh = load_mesh(write(tmp_path / "groups.obj", text))
    assert mesh.n_vertices == 4
    assert sorted(map(tuple, mesh.faces.tolist())) == [(0, 1, 2), (1, 3, 2)]


def test_glb_with_two_separate_meshes_is_refused(tmp_path):
    scene = trimesh.Scene([trimesh.creation.box(), trimesh.creation.icosphere(1)])
    path = write(tmp_path / "two.glb", scene.export(file_type="glb"))
    with pytest.raises(MeshError) as excinfo:
        load_mesh(path)
    one_line_error(excinfo, path, "2 separate geometries")


def test_glb_node_transform_is_applied(tmp_path):
    box = trimesh.creation.box()
    scene = trimesh.Scene()
    scene.add_geometry(box, transform=trimesh.transformations.translation_matrix([1, 2, 3]))
    mesh = load_mesh(write(tmp_path / "moved.glb", scene.export(file_type="glb")))
    assert np.allclose(mesh.vertices, box.vertices + [1, 2, 3])


BAD_FILES = {
    "empty.obj": ("", ["empty file"]),
    "garbage.obj": ("hello world\nfoo bar\n", ["no vertices or faces"]),
    "garbage.ply": ("hello", ["cannot read as PLY"]),
    "garbage.off": ("hello", ["cannot read as OFF"]),
    "garbage.glb": ("hello", ["cannot read as GLB"]),
    "garbage.stl": ("hello\x00\x01", ["no vertices or faces"]),
    "points.obj": ("v 0 0 0\nv 1 0 0\nv 0 1 0\n", ["no faces", "point cloud"]),
    "nan.obj": ("v 0 0 nan\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", ["NaN or Inf"]),
    "inf.off": ("OFF\n3 1 0\n0 0 inf\n1 0 0\n0 1 0\n3 0 1 2\n", ["NaN or Inf"]),
    "range.obj": ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", ["out of range"]),
    "range.off": ("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 5\n", ["outside the range"]),
    "range.ply": (
        PLY_HEADER.format(n=3)
        + "element face 1\nproperty list uchar int vertex_indices\nend_header\n"
        + "0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n",
        ["out of range"],
    ),
    "degenerate.obj": ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 1 2\n", ["degenerate"]),
    "strips.ply": (  # what the original igea file looked like: trimesh reads it as empty
        PLY_HEADER.format(n=4)
        + "element tristrips 1\nproperty list int int vertex_indices\nend_header\n"
        + "0 0 0\n1 0 0\n0 1 0\n1 1 0\n4 0 1 2 3\n",
        ["no faces", "tristrips", "triangle strips"],
    ),
    "mesh.mtl": ("newmtl a\n", ["unsupported extension"]),
}


@pytest.mark.parametrize("name", sorted(BAD_FILES))
def test_bad_files_raise_one_line_mesh_error(tmp_path, name):
    text, words = BAD_FILES[name]
    path = write(tmp_path / name, text)
    with pytest.raises(MeshError) as excinfo:
        load_mesh(path)
    one_line_error(excinfo, path, *words)


def test_missing_file_and_directory(tmp_path):
    with pytest.raises(MeshError) as excinfo:
        load_mesh(tmp_path / "nope.obj")
    one_line_error(excinfo, tmp_path / "nope.obj", "no such file")
    (tmp_path / "dir.obj").mkdir()
    with pytest.raises(MeshError, match="not a regular file"):
        load_mesh(tmp_path / "dir.obj")
    assert issubclass(MeshError, ValueError)


def test_ply_reads_colours_uvs_normals_and_extra_properties(tmp_path):
    text = (
        "ply\nformat ascii 1.0\nelement vertex 4\n"
        + "".join(f"property double {k}\n" for k in ("x", "y", "z", "nx", "ny", "nz"))
        + "property uchar red\nproperty uchar green\nproperty uchar blue\n"
        + "property float quality\nproperty float s\nproperty float t\n"
        + "element face 2\nproperty list uchar int vertex_indices\n"
        + "property uchar red\nproperty uchar green\nproperty uchar blue\nproperty int label\n"
        + "end_header\n"
        + "0 0 0 0 0 1 255 0 0 0.5 0 0\n1 0 0 0 0 1 0 255 0 1.5 1 0\n"
        + "0 1 0 0 0 1 0 0 255 2.5 0 1\n0.1 0.2 0.3 0 0 1 1 2 3 3.5 0.5 0.5\n"
        + "3 0 1 2 10 20 30 7\n3 3 2 1 40 50 60 8\n"
    )
    mesh = load_mesh(write(tmp_path / "props.ply", text))
    attrs = mesh.attributes
    assert mesh.vertices[3].tolist() == [0.1, 0.2, 0.3]
    assert attrs.ply_encoding == "ascii"
    assert attrs.vertex_colors.tolist() == [
        [255, 0, 0, 255],
        [0, 255, 0, 255],
        [0, 0, 255, 255],
        [1, 2, 3, 255],
    ]
    assert attrs.face_colors.tolist() == [[10, 20, 30, 255], [40, 50, 60, 255]]
    assert attrs.uv.tolist() == [[0, 0], [1, 0], [0, 1], [0.5, 0.5]]
    assert np.array_equal(attrs.vertex_normals, np.tile([0.0, 0.0, 1.0], (4, 1)))
    assert attrs.vertex_properties["quality"].dtype == np.float32
    assert attrs.vertex_properties["quality"].tolist() == [0.5, 1.5, 2.5, 3.5]
    assert attrs.face_properties["label"].tolist() == [7, 8]


# ------------------------------------------------------------------------------------------
# saving and round trips

# (extension, save keyword arguments): every format and both PLY encodings
ROUND_TRIPS = [
    ("obj", {}),
    ("ply", {"ply_encoding": "ascii"}),
    ("ply", {"ply_encoding": "binary"}),
    ("off", {}),
    ("glb", {}),
]
EXACT = {"obj", "ply", "off"}  # float64 text (17 significant digits) or binary double


@pytest.mark.parametrize(
    ("ext", "kwargs"), ROUND_TRIPS, ids=["obj", "ply-ascii", "ply-bin", "off", "glb"]
)
def test_round_trip_geometry(tmp_path, ext, kwargs):
    mesh = scrambled_sphere()
    path = tmp_path / f"mesh.{ext}"
    save_mesh(mesh, path, **kwargs)
    loaded = load_mesh(path)
    assert np.array_equal(loaded.faces, mesh.faces)
    assert loaded.n_vertices == mesh.n_vertices  # unreferenced vertices kept, order kept
    if ext in EXACT:
        assert np.array_equal(loaded.vertices, mesh.vertices)  # bit-exact float64
        np.testing.assert_allclose(loaded.vertices, mesh.vertices, rtol=1e-15, atol=0)
    else:  # glTF positions are float32 by specification
        assert np.array_equal(loaded.vertices, mesh.vertices.astype(np.float32).astype(np.float64))
    assert loaded.attributes.source_format == ext


@pytest.mark.parametrize(
    ("ext", "kwargs"), ROUND_TRIPS, ids=["obj", "ply-ascii", "ply-bin", "off", "glb"]
)
def test_round_trip_attributes(tmp_path, ext, kwargs):
    rng = np.random.default_rng(5)
    mesh = scrambled_sphere()
    extra = {}
    if ext == "ply":
        extra = {
            "face_colors": rng.integers(0, 256, (mesh.n_faces, 4)).astype(np.uint8),
            "vertex_properties": {"quality": rng.random(mesh.n_vertices).astype(np.float32)},
            "face_properties": {"label": np.arange(mesh.n_faces, dtype=np.int32)},
        }
    mesh = decorated(mesh, alpha=ext != "obj", **extra)
    path = tmp_path / f"mesh.{ext}"
    if ext == "off":
        with pytest.warns(MeshIOWarning, match="OFF cannot store vertex colours, UVs"):
            save_mesh(mesh, path, **kwargs)
        assert load_mesh(path).attributes.names() == []
        return
    save_mesh(mesh, path, **kwargs)
    loaded = load_mesh(path).attributes
    assert np.array_equal(loaded.vertex_colors, mesh.attributes.vertex_colors)
    if ext == "glb":
        np.testing.assert_allclose(loaded.uv, mesh.attributes.uv, rtol=0, atol=1e-7)  # float32
    else:
        assert np.array_equal(loaded.uv, mesh.attributes.uv)
    if ext == "ply":
        assert np.array_equal(loaded.face_colors, extra["face_colors"])
        quality = loaded.vertex_properties["quality"]
        assert quality.dtype == np.float32 and np.array_equal(
            quality, extra["vertex_properties"]["quality"]
        )
        assert np.array_equal(loaded.face_properties["label"], np.arange(mesh.n_faces))
        assert loaded.ply_encoding == (
            "ascii" if kwargs["ply_encoding"] == "ascii" else "binary_little_endian"
        )


@pytest.mark.parametrize("ext", ["obj", "ply", "glb"])
def test_normals_are_recomputed_after_with_vertices(tmp_path, ext):
    mesh = scrambled_sphere(unreferenced=0)
    stored = np.array(trimesh.Trimesh(mesh.vertices, mesh.faces, process=False).vertex_normals)
    with_normals = Mesh(mesh.vertices, mesh.faces, MeshAttributes(vertex_normals=stored))
    save_mesh(with_normals, tmp_path / f"a.{ext}")
    loaded = load_mesh(tmp_path / f"a.{ext}")
    atol = 1e-7 if ext == "glb" else 0
    np.testing.assert_allclose(loaded.attributes.vertex_normals, stored, rtol=0, atol=atol)
    # squash along z: the stored normals are now wrong and must be recomputed on save
    moved = loaded.with_vertices(loaded.vertices * [1.0, 1.0, 0.25])
    save_mesh(moved, tmp_path / f"b.{ext}")
    again = load_mesh(tmp_path / f"b.{ext}").attributes.vertex_normals
    fresh = trimesh.Trimesh(moved.vertices, moved.faces, process=False).vertex_normals
    np.testing.assert_allclose(again, fresh, rtol=0, atol=max(atol, 1e-15))
    assert np.abs(again - stored).max() > 0.1


def test_ply_binary_stores_doubles_and_ascii_source_stays_ascii(tmp_path):
    mesh = scrambled_sphere()
    save_mesh(mesh, tmp_path / "a.ply")
    header = (tmp_path / "a.ply").read_bytes()[:300]
    assert b"format binary_little_endian" in header and b"property double x" in header
    save_mesh(mesh, tmp_path / "b.ply", ply_encoding="ascii")
    from_ascii = load_mesh(tmp_path / "b.ply")
    save_mesh(from_ascii, tmp_path / "c.ply")  # default: keep the source's ASCII encoding
    assert (tmp_path / "c.ply").read_bytes().startswith(b"ply\nformat ascii 1.0\n")
    with pytest.raises(MeshError, match="ply_encoding"):
        save_mesh(mesh, tmp_path / "d.ply", ply_encoding="utf8")


def test_text_formats_write_17_significant_digits(tmp_path):
    mesh = Mesh([[0.1, 1 / 3, 2.0**-40], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]])
    save_mesh(mesh, tmp_path / "a.obj")
    line = (tmp_path / "a.obj").read_text().splitlines()[1]
    assert line == "v 0.10000000000000001 0.33333333333333331 9.0949470177292824e-13"
    assert np.array_equal(load_mesh(tmp_path / "a.obj").vertices, mesh.vertices)


def test_stl_round_trip_is_an_honest_float32_triangle_soup(tmp_path):
    mesh = decorated(scrambled_sphere())  # with unreferenced vertices, UVs and colours
    path = tmp_path / "a.stl"
    with pytest.warns(MeshIOWarning, match="STL cannot store .*2 unreferenced vertices"):
        save_mesh(mesh, path)
    loaded = load_mesh(path)
    # STL keeps neither shared vertices nor order nor attributes: 3 corners per face
    assert loaded.n_faces == mesh.n_faces and loaded.n_vertices == 3 * mesh.n_faces
    assert np.array_equal(loaded.faces, np.arange(3 * mesh.n_faces).reshape(-1, 3))
    corners = mesh.vertices[mesh.faces].reshape(-1, 3)
    assert np.array_equal(loaded.vertices, corners.astype(np.float32).astype(np.float64))
    assert loaded.attributes.names() == []


def test_obj_material_is_written_next_to_the_obj(tmp_path):
    material = trimesh.visual.material.SimpleMaterial(diffuse=[200, 10, 10, 255], name="red")
    mesh = decorated(scrambled_sphere(), alpha=False, material=material)
    save_mesh(mesh, tmp_path / "cup.obj")
    assert (tmp_path / "cup.mtl").is_file()
    assert "mtllib cup.mtl" in (tmp_path / "cup.obj").read_text()
    loaded = load_mesh(tmp_path / "cup.obj")
    assert loaded.attributes.material.diffuse.tolist() == [200, 10, 10, 255]
    assert np.array_equal(loaded.attributes.uv, mesh.attributes.uv)
    # the companion obeys the no-overwrite rule too, and nothing is written then
    (tmp_path / "cup.obj").rename(tmp_path / "old.obj")
    with pytest.raises(FileExistsError, match="cup.mtl"):
        save_mesh(mesh, tmp_path / "cup.obj")
    assert not (tmp_path / "cup.obj").exists()


def test_glb_keeps_material_colour(tmp_path):
    material = trimesh.visual.material.PBRMaterial(baseColorFactor=[10, 200, 10, 255])
    mesh = Mesh(
        scrambled_sphere().vertices, scrambled_sphere().faces, MeshAttributes(material=material)
    )
    save_mesh(mesh, tmp_path / "a.glb")
    loaded = load_mesh(tmp_path / "a.glb").attributes.material
    assert np.array_equal(loaded.baseColorFactor, [10, 200, 10, 255])


def test_unsupported_attributes_warn(tmp_path):
    mesh = decorated(scrambled_sphere())  # alpha != 255
    with pytest.warns(MeshIOWarning, match="alpha"):
        save_mesh(mesh, tmp_path / "a.obj")
    faces = Mesh(
        mesh.vertices, mesh.faces, MeshAttributes(face_colors=np.zeros((320, 4), np.uint8))
    )
    with pytest.warns(MeshIOWarning, match="GLB cannot store face colours"):
        save_mesh(faces, tmp_path / "a.glb")


# ------------------------------------------------------------------------------------------
# overwrite protection and atomic writes


@pytest.mark.parametrize("ext", FORMATS)
def test_existing_file_is_never_overwritten_unless_asked(tmp_path, ext):
    path = tmp_path / f"input.{ext}"
    save_quiet(scrambled_sphere(seed=1), path)
    before = path.read_bytes()
    mesh = load_quiet(path)
    with pytest.raises(FileExistsError) as excinfo:
        save_mesh(mesh.with_vertices(mesh.vertices + 1.0), path)
    assert "\n" not in str(excinfo.value) and str(path) in str(excinfo.value)
    assert path.read_bytes() == before
    save_quiet(mesh.with_vertices(mesh.vertices + 1.0), path, overwrite=True)
    assert path.read_bytes() != before
    assert [p.name for p in tmp_path.iterdir()] == [path.name]  # no temporary files left


@pytest.mark.parametrize("overwrite", [False, True])
def test_failure_mid_write_leaves_no_file(tmp_path, monkeypatch, overwrite):
    path = tmp_path / "mesh.ply"
    if overwrite:
        save_mesh(scrambled_sphere(seed=2), path)
    before = path.read_bytes() if overwrite else None

    def broken_fsync(fd):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "fsync", broken_fsync)
    with pytest.raises(OSError, match="No space left"):
        save_mesh(scrambled_sphere(), path, overwrite=overwrite)
    monkeypatch.undo()
    names = [p.name for p in tmp_path.iterdir()]
    if overwrite:
        assert names == [path.name] and path.read_bytes() == before  # old file intact
    else:
        assert names == []  # neither the target nor a temporary file


def test_failure_while_writing_the_obj_removes_its_new_companions(tmp_path, monkeypatch):
    material = trimesh.visual.material.SimpleMaterial(diffuse=[1, 2, 3, 255], name="m")
    mesh = decorated(scrambled_sphere(), alpha=False, material=material)
    real = atomic.atomic_write

    def fail_on_obj(target, data, overwrite):
        if target.suffix == ".obj":
            raise OSError("disk on fire")
        real(target, data, overwrite)

    monkeypatch.setattr(writers, "atomic_write", fail_on_obj)
    with pytest.raises(OSError, match="disk on fire"):
        save_mesh(mesh, tmp_path / "a.obj")
    assert list(tmp_path.iterdir()) == []


def test_save_errors(tmp_path):
    mesh = scrambled_sphere()
    with pytest.raises(MeshError, match="unsupported extension"):
        save_mesh(mesh, tmp_path / "a.xyz")
    with pytest.raises(MeshError, match="does not exist"):
        save_mesh(mesh, tmp_path / "missing" / "a.obj")
    with pytest.raises(TypeError):
        save_mesh(trimesh.creation.box(), tmp_path / "a.obj")


def test_saved_file_has_normal_permissions(tmp_path):
    save_mesh(scrambled_sphere(), tmp_path / "a.off")
    umask = os.umask(0)
    os.umask(umask)
    assert (tmp_path / "a.off").stat().st_mode & 0o777 == 0o666 & ~umask


# ------------------------------------------------------------------------------------------
# the reference meshes of the paper (integration)


def _readme_counts(readme: Path) -> dict[str, tuple[int, int]]:
    counts = {}
    for name, vertices, faces in re.findall(
        r"^\| (\w+\.\w+) \| ([\d,]+) \| ([\d,]+) \|", readme.read_text(), re.M
    ):
        counts[name] = (int(vertices.replace(",", "")), int(faces.replace(",", "")))
    return counts


@pytest.mark.skipif(
    not SHARED_MESHES.is_dir(), reason=f"reference meshes not found at {SHARED_MESHES}"
)
def test_reference_meshes(tmp_path):
    readme = _readme_counts(SHARED_MESHES / "README.md")
    assert set(readme) == {"bunny.obj", "horse.ply", "igea.ply", "fandisk.obj"}
    for name, (referenced, faces) in readme.items():
        path = SHARED_MESHES / name
        mesh = load_mesh(path)
        assert mesh.n_faces == faces, name
        # the README counts referenced vertices; the file's own vertex list is kept whole
        assert len(np.unique(mesh.faces)) == referenced, name
        if name.endswith(".obj"):
            file_vertices = len(re.findall(rb"^v ", path.read_bytes(), re.M))
        else:
            file_vertices = int(
                re.search(rb"element vertex (\d+)", path.read_bytes()[:2000]).group(1)
            )
        assert mesh.n_vertices == file_vertices, name
    bunny = load_mesh(SHARED_MESHES / "bunny.obj")
    assert bunny.n_vertices == 35_947 and bunny.n_vertices - 34_834 == 1_113  # unreferenced
    assert load_mesh(SHARED_MESHES / "horse.ply").attributes.vertex_normals is not None
    for ext in ("obj", "ply"):  # the full bunny survives a round trip exactly
        save_mesh(bunny, tmp_path / f"bunny.{ext}")
        again = load_mesh(tmp_path / f"bunny.{ext}")
        assert np.array_equal(again.vertices, bunny.vertices)
        assert np.array_equal(again.faces, bunny.faces)


def test_io_facade_re_exports_the_modules():
    from jaxmark.mesh import io

    assert io.Mesh is Mesh and io.load_mesh is load_mesh and io.save_mesh is save_mesh
    assert all(hasattr(io, name) for name in io.__all__)


def test_trimesh_is_imported_only_to_read_or_write_a_file(tmp_path):
    """The Mesh type, the scheme and the io façade do not load trimesh (0.7 s); a load does."""
    code = (
        "import sys, numpy as np, jaxmark.scheme.watermark, jaxmark.mesh.io, jaxmark.batch\n"
        "from jaxmark import Mesh, detect, load_mesh, save_mesh\n"
        "m = Mesh(vertices=np.eye(3), faces=[[0, 1, 2]])\n"
        "before = 'trimesh' in sys.modules\n"
        "save_mesh(m, sys.argv[1]); load_mesh(sys.argv[1])\n"
        "print(before, 'trimesh' in sys.modules)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code, str(tmp_path / "t.obj")], capture_output=True, text=True,
        timeout=120, env={**os.environ, "JAXMARK_CACHE_DIR": "off"},
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["False", "True"]
