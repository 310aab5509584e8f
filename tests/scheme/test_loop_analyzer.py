"""Both analyses give the closed loop one interface (no probing with hasattr)."""

import numpy as np

import jaxmark
from jaxmark.scheme.analysis import Analyzer
from jaxmark.scheme.embedder import LoopAnalyzer
from jaxmark.scheme.surface import SurfaceAnalyzer


def test_both_analyzers_give_the_loop_its_interface():
    v, f = jaxmark.bumpy_blob(subdivisions=3)
    st = jaxmark.key_streams("loop interface")
    smoothed = Analyzer(len(v), f, jaxmark.Params(n_patches=3, n_high=6))
    surface = SurfaceAnalyzer(len(v), f, jaxmark.Params(analysis="surface", n_patches=3, n_high=6))
    assert isinstance(smoothed, LoopAnalyzer) and isinstance(surface, LoopAnalyzer)
    # The paper's analysis: no constraint rows, the step along d x / d u.
    a = smoothed.analyze(v, st)
    assert smoothed.frame_constraints(a) is None and smoothed.step_directions(a) is None
    # The surface analysis: the enclosed volume's 10 moments held, steps along the
    # unit vertex normals.
    b = surface.analyze(v, st)
    assert surface.frame_constraints(b).shape == (10, len(surface.vertices))
    d = surface.step_directions(b)
    assert d.shape == (len(surface.vertices), 3)
    assert np.allclose(np.linalg.norm(d, axis=1), 1.0)
