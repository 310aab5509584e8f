"""jaxmark.mesh: mesh I/O, geometry, hole filling, smoothing, the normalization
frame, heat geodesics and procedural meshes (Section IV.A).

The public names below are re-exported by name and imported on first use (PEP 562),
so that importing one module of the package does not import all of it (libigl,
trimesh). The modules: :mod:`.mesh_type`, :mod:`.loaders`, :mod:`.writers`,
:mod:`.io` (the I/O façade), :mod:`.formats`, :mod:`.errors`, :mod:`.geometry`,
:mod:`.holes`, :mod:`.smoothing`, :mod:`.frame`, :mod:`.volume`, :mod:`.geodesics`,
:mod:`.procedural`, :mod:`.zoo`.
"""

from jaxmark._lazy import lazy_exports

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

__all__ = sorted(_LAZY)
__getattr__, __dir__ = lazy_exports(__name__, _LAZY)
