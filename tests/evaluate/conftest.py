"""Fixtures of the harness tests. ``baseline`` runs the small evaluation (see
``eval_helpers``) once through the command line, inline; the resume,
process-pool and Dask tests compare their output with it."""

from pathlib import Path

import pytest
from eval_helpers import small_argv

from jaxmark import Mesh, bumpy_blob, save_mesh


@pytest.fixture(scope="session")
def blob_file(tmp_path_factory) -> Path:
    v, f = bumpy_blob(4)
    path = tmp_path_factory.mktemp("eval_mesh") / "blob.ply"
    save_mesh(Mesh(vertices=v, faces=f), path)
    return path


@pytest.fixture(scope="session")
def baseline(blob_file, tmp_path_factory) -> Path:
    """An uninterrupted run of the small evaluation through ``jaxmark.cli.main``."""
    from jaxmark.cli import main

    out = tmp_path_factory.mktemp("eval_baseline")
    assert main(small_argv(blob_file, out)) == 0
    return out
