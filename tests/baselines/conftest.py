"""Fixtures for the baseline tests: procedural meshes, keys derived once, marked meshes."""

from pathlib import Path

import numpy as np
import pytest

import jaxmark
from jaxmark.baselines import ChoParams, cho2007, cho_key

SHARED_MESHES = Path(__file__).resolve().parents[2].parent / "shared" / "meshes"


@pytest.fixture(scope="session")
def blob():
    """jaxmark.bumpy_blob(5): 10,242 vertices, asymmetric, closed."""
    v, f = jaxmark.bumpy_blob(5)
    return jaxmark.Mesh(v, f)


@pytest.fixture(scope="session")
def small_blob():
    """jaxmark.bumpy_blob(4): 2,562 vertices."""
    v, f = jaxmark.bumpy_blob(4, seed=3)
    return jaxmark.Mesh(v, f)


@pytest.fixture(scope="session")
def key():
    return cho_key("baseline test key")


@pytest.fixture(scope="session", params=["mean", "variance"])
def marked(request, blob, key):
    """(params, payload, marked mesh, trace) for each method, explicit random payload."""
    params = ChoParams(method=request.param)
    payload = np.random.default_rng(7).integers(0, 2, params.n_bits)
    mesh, trace = cho2007.embed(blob, key, payload, params, return_trace=True)
    return params, payload, mesh, trace


@pytest.fixture(scope="session")
def bunny():
    """../shared/meshes/bunny.obj (35,947 vertices, 1,113 unreferenced); skip if absent."""
    path = SHARED_MESHES / "bunny.obj"
    if not path.exists():
        pytest.skip(f"reference mesh {path} not available")
    return jaxmark.load_mesh(path)
