"""jaxmark.mesh: mesh I/O, geometry, hole filling, smoothing, the normalization
frame, heat geodesics and procedural meshes (Section IV.A).

The public names below are re-exported by name and imported on first use (PEP 562),
so that importing one module of the package does not import all of it (libigl,
trimesh). The modules: :mod:`.mesh_type`, :mod:`.loaders`, :mod:`.writers`,
:mod:`.io` (the I/O façade), :mod:`.formats`, :mod:`.errors`, :mod:`.geometry`,
:mod:`.holes`, :mod:`.smoothing`, :mod:`.frame`, :mod:`.volume`, :mod:`.geodesics`,
:mod:`.procedural`, :mod:`.zoo`, :mod:`.weld`.
"""

from jaxmark._lazy import lazy_exports

# the public names, by the module that defines them
_EXPORTS = {
    ".mesh_type": ("Mesh", "MeshAttributes"),
    ".errors": ("MeshError", "MeshIOWarning"),
    ".loaders": ("load_mesh",),
    ".writers": ("save_mesh",),
    ".formats": ("FORMATS",),
    ".geometry": (
        "adjacency",
        "boundary_loops",
        "connected_components",
        "face_areas",
        "face_normals_areas",
        "vertex_areas",
        "vertex_normals",
    ),
    ".holes": ("FilledMesh", "fill_holes"),
    ".smoothing": ("Smoother", "SmoothingParams"),
    ".frame": ("Frame", "normalization_frame"),
    ".volume": ("volume_frame", "volume_moments"),
    ".geodesics": ("HeatGeodesics",),
    ".procedural": ("bumpy_blob", "bumpy_torus"),
    ".zoo": ("TOPOLOGY", "ZOO", "zoo_mesh"),
    ".weld": ("analysis_faces",),
}
_LAZY = {name: __name__ + module for module, names in _EXPORTS.items() for name in names}

__all__ = sorted(_LAZY)
__getattr__, __dir__ = lazy_exports(__name__, _LAZY)
