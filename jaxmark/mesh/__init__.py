"""jaxmark.mesh: mesh I/O, geometry, hole filling, smoothing, the normalization
frame, heat geodesics and procedural meshes (Section IV.A).

The public names below are re-exported by name and imported on first use (PEP 562),
so that importing one module of the package does not import all of it (libigl,
trimesh). The modules: :mod:`.mesh_type`, :mod:`.loaders`, :mod:`.writers`,
:mod:`.io` (the I/O façade), :mod:`.formats`, :mod:`.errors`, :mod:`.geometry`,
:mod:`.holes`, :mod:`.smoothing`, :mod:`.frame`, :mod:`.volume`, :mod:`.geodesics`,
:mod:`.procedural`, :mod:`.zoo`.
"""

from typing import TYPE_CHECKING

# name -> the module that defines it
_LAZY = {
    "Mesh": "jaxmark.mesh.mesh_type",
    "MeshAttributes": "jaxmark.mesh.mesh_type",
    "MeshError": "jaxmark.mesh.errors",
    "MeshIOWarning": "jaxmark.mesh.errors",
    "load_mesh": "jaxmark.mesh.loaders",
    "save_mesh": "jaxmark.mesh.writers",
    "FORMATS": "jaxmark.mesh.formats",
    "adjacency": "jaxmark.mesh.geometry",
    "boundary_loops": "jaxmark.mesh.geometry",
    "connected_components": "jaxmark.mesh.geometry",
    "face_areas": "jaxmark.mesh.geometry",
    "face_normals_areas": "jaxmark.mesh.geometry",
    "vertex_areas": "jaxmark.mesh.geometry",
    "vertex_normals": "jaxmark.mesh.geometry",
    "FilledMesh": "jaxmark.mesh.holes",
    "fill_holes": "jaxmark.mesh.holes",
    "Smoother": "jaxmark.mesh.smoothing",
    "SmoothingParams": "jaxmark.mesh.smoothing",
    "Frame": "jaxmark.mesh.frame",
    "normalization_frame": "jaxmark.mesh.frame",
    "volume_frame": "jaxmark.mesh.volume",
    "volume_moments": "jaxmark.mesh.volume",
    "HeatGeodesics": "jaxmark.mesh.geodesics",
    "bumpy_blob": "jaxmark.mesh.procedural",
    "bumpy_torus": "jaxmark.mesh.procedural",
    "TOPOLOGY": "jaxmark.mesh.zoo",
    "ZOO": "jaxmark.mesh.zoo",
    "zoo_mesh": "jaxmark.mesh.zoo",
}

__all__ = [
    "FORMATS",
    "FilledMesh",
    "Frame",
    "HeatGeodesics",
    "Mesh",
    "MeshAttributes",
    "MeshError",
    "MeshIOWarning",
    "Smoother",
    "SmoothingParams",
    "TOPOLOGY",
    "ZOO",
    "adjacency",
    "boundary_loops",
    "bumpy_blob",
    "bumpy_torus",
    "connected_components",
    "face_areas",
    "face_normals_areas",
    "fill_holes",
    "load_mesh",
    "normalization_frame",
    "save_mesh",
    "vertex_areas",
    "vertex_normals",
    "volume_frame",
    "volume_moments",
    "zoo_mesh",
]


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # later look-ups skip this function
    return value


def __dir__():
    return sorted(set(globals()) | set(_LAZY))


if TYPE_CHECKING:  # for type checkers and IDEs: the names as they resolve
    from jaxmark.mesh.errors import MeshError, MeshIOWarning  # noqa: F401
    from jaxmark.mesh.formats import FORMATS  # noqa: F401
    from jaxmark.mesh.frame import Frame, normalization_frame  # noqa: F401
    from jaxmark.mesh.geodesics import HeatGeodesics  # noqa: F401
    from jaxmark.mesh.geometry import (
        adjacency,
        boundary_loops,
        connected_components,
        face_areas,
        face_normals_areas,
        vertex_areas,
        vertex_normals,
    )  # noqa: F401
    from jaxmark.mesh.holes import FilledMesh, fill_holes  # noqa: F401
    from jaxmark.mesh.loaders import load_mesh  # noqa: F401
    from jaxmark.mesh.mesh_type import Mesh, MeshAttributes  # noqa: F401
    from jaxmark.mesh.procedural import bumpy_blob, bumpy_torus  # noqa: F401
    from jaxmark.mesh.smoothing import Smoother, SmoothingParams  # noqa: F401
    from jaxmark.mesh.volume import volume_frame, volume_moments  # noqa: F401
    from jaxmark.mesh.writers import save_mesh  # noqa: F401
    from jaxmark.mesh.zoo import TOPOLOGY, ZOO, zoo_mesh  # noqa: F401
