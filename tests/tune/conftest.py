"""Shared fixtures of the tuner tests: the small procedural mesh and its analysis."""

import numpy as np
import pytest

import jaxmark
from jaxmark import Mesh, Params
from jaxmark.scheme.analysis import Analyzer
from jaxmark.scheme.keys import key_streams

PARAMS = Params(n_patches=3, n_high=8)
KEY = "tune test key"


@pytest.fixture(scope="session")
def blob():
    v, f = jaxmark.bumpy_blob(4)
    return np.asarray(v), np.asarray(f)


@pytest.fixture(scope="session")
def analysed(blob):
    v, f = blob
    an = Analyzer(len(v), f, PARAMS)
    streams = key_streams(KEY)
    return an, an.analyze(v, streams), streams


@pytest.fixture(scope="session")
def marked(blob):
    v, f = blob
    return jaxmark.embed(Mesh(vertices=v, faces=f), KEY, PARAMS)
