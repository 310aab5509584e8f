"""jaxmark.tune: gradient-based strength tuning and adversarial attacks (optax).

Built on the differentiable analysis (:mod:`jaxmark.tune.analysis`: the blind
analysis with its charts frozen is a smooth JAX function of the vertex
positions) and differentiable attacks (:mod:`jaxmark.tune.attacks`):

* :mod:`jaxmark.tune.strengths` -- per-degree strengths c_n maximizing the
  detection margin of D_L under a set of attacks within an MRMS budget
  (:func:`~jaxmark.tune.strengths.tune`, :class:`~jaxmark.tune.strengths.StrengthTuner`
  in optax's init/update style, :class:`~jaxmark.tune.strengths.TunedStrengths`
  saved as JSON);
* :mod:`jaxmark.tune.adversarial` -- vertex perturbations that drive D_L under its
  threshold within an MRMS or Hausdorff budget, with the key (white box) and
  without it (random-layout surrogate), and the MRMS at which they, noise and
  Taubin smoothing defeat the detector.

Tuned strengths reach ``embed`` and ``detect`` as parameters:
``TunedStrengths.params(base)`` is ``base`` with ``strengths_by_degree`` set
(granularity "band": with ``strength``/``strength_high`` set).
"""

from jaxmark.tune import adversarial, analysis, attacks, strengths
from jaxmark.tune.adversarial import AdversarialResult, compare, no_key, white_box
from jaxmark.tune.analysis import DiffAnalysis, detection_value, normal_rms
from jaxmark.tune.strengths import StrengthTuner, TunedStrengths, build_problem, tune

__all__ = [
    "AdversarialResult",
    "DiffAnalysis",
    "StrengthTuner",
    "TunedStrengths",
    "adversarial",
    "analysis",
    "attacks",
    "build_problem",
    "compare",
    "detection_value",
    "no_key",
    "normal_rms",
    "strengths",
    "tune",
    "white_box",
]
