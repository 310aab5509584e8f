"""jaxmark.mesh: mesh I/O, geometry, hole filling, smoothing, the normalization
frame, heat geodesics and procedural meshes (Section IV.A)."""
