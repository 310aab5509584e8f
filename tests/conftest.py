"""Shared fixtures: procedural meshes and the location of the shared reference meshes."""

from pathlib import Path

import numpy as np
import pytest

SHARED_MESHES = Path(__file__).resolve().parents[1].parent / "shared" / "meshes"


def shared_mesh(name: str) -> Path:
    """Path of a reference mesh, or skip the test with a reason when it is absent."""
    path = SHARED_MESHES / name
    if not path.exists():
        pytest.skip(f"reference mesh {path} not available (../shared/meshes is absent)")
    return path


def _random_rotation(seed: int) -> np.ndarray:
    """A proper rotation (3, 3), uniform on SO(3), from a seed."""
    q, r = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q


@pytest.fixture
def random_rotation():
    """The function seed -> a proper rotation (3, 3), uniform on SO(3)."""
    return _random_rotation
