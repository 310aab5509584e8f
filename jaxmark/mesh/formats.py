"""The file formats jaxmark reads and writes, and the conventions they share.

:data:`FORMATS` are the extensions :func:`~jaxmark.mesh.io.load_mesh` and
:func:`~jaxmark.mesh.io.save_mesh` handle. The PLY tables say which scalar types an
extra property may have and which property names :class:`~jaxmark.mesh.io.MeshAttributes`
fields already stand for; the material helpers tell trimesh's placeholder materials
from real ones, in reading and in writing alike.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

# trimesh (0.7 s to import) is imported by the functions that use it, so that
# importing the Mesh type or the scheme does not load it.
from jaxmark.mesh.errors import MeshError

__all__ = [
    "FORMATS",
    "PLY_FACE_RESERVED",
    "PLY_TYPES",
    "PLY_UV_NAMES",
    "PLY_VERTEX_RESERVED",
    "format_of",
    "is_placeholder_material",
    "material_or_blank",
]


#: Extensions (lower case, no dot) that :func:`load_mesh` and :func:`save_mesh` handle.
FORMATS = ("obj", "ply", "off", "stl", "glb")

# PLY scalar types by numpy dtype, and the numpy dtypes an extra property may have.
PLY_TYPES = {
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
PLY_VERTEX_RESERVED = frozenset(
    "x y z nx ny nz red green blue alpha texture_u texture_v u v s t".split()
)
PLY_FACE_RESERVED = frozenset("vertex_indices vertex_index red green blue alpha texcoord".split())
PLY_UV_NAMES = (("texture_u", "texture_v"), ("u", "v"), ("s", "t"))


def format_of(path: Path) -> str:
    fmt = path.suffix.lower().lstrip(".")
    if fmt not in FORMATS:
        raise MeshError(
            f"{path}: unsupported extension {path.suffix!r} (supported: "
            + ", ".join("." + f for f in FORMATS)
            + ")"
        )
    return fmt


def is_placeholder_material(material: Any) -> bool:
    """True for None and for the blank materials trimesh invents for a bare UV array.

    That is trimesh's ``empty_material()`` (an unnamed SimpleMaterial without MTL values,
    made by the OBJ reader) and a PBRMaterial holding nothing but ``doubleSided=False``
    (what a GLB written from UVs without a material reads back as).
    """
    if material is None:
        return True
    import trimesh

    if type(material) is trimesh.visual.material.SimpleMaterial:
        return vars(material).get("_name") is None and not getattr(material, "kwargs", None)
    if type(material) is trimesh.visual.material.PBRMaterial:
        data = getattr(material, "_data", None)
        return isinstance(data, dict) and all(
            value is None or (key == "doubleSided" and value is False)
            for key, value in data.items()
        )
    return False


def material_or_blank(material: Any) -> Any:
    # TextureVisuals(material=None) makes a placeholder image, which needs Pillow.
    import trimesh

    return trimesh.visual.material.PBRMaterial() if material is None else material
