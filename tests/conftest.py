"""Shared fixtures: procedural meshes and the location of the shared reference meshes."""

from pathlib import Path

import pytest

SHARED_MESHES = Path(__file__).resolve().parents[1].parent / "shared" / "meshes"


def shared_mesh(name: str) -> Path:
    """Path of a reference mesh, or skip the test with a reason when it is absent."""
    path = SHARED_MESHES / name
    if not path.exists():
        pytest.skip(f"reference mesh {path} not available (../shared/meshes is absent)")
    return path
