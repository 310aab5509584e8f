"""Baseline watermarking methods measured in jaxmark's own harness.

* :mod:`jaxmark.baselines.cho2007`: Cho, Prost and Jung (IEEE TSP 2007), Method I
  (bin mean) and Method II (bin variance) of the vertex-norm distribution.
* :mod:`jaxmark.baselines.binomial`: zero-bit detection from bit matches (binomial tail).
* :mod:`jaxmark.baselines.strength`: the strength of any method for a requested MRMS.

For an evaluation harness, :data:`METHODS` maps the command-line names ``cho-mean`` and
``cho-variance`` to :class:`BaselineMethod` adapters with one interface::

    m = get_method("cho-mean", n_bits=64)           # ChoParams overrides
    marked = m.embed(mesh, key)                     # payload: the key's own
    det = m.detect(attacked, key)                   # ChoDetection
    h0 = m.detect_many(attacked, wrong_keys)        # bins computed once
    score = m.score(det)                            # -log10 P_fa, larger = more marked
    ber = det.ber                                   # multi-bit figure
    alpha = m.strength_for_mrms(mesh, key, 0.41e-4) # equal-distortion operating point
    m2 = m.with_strength(alpha)
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from jaxmark.baselines import cho2007
from jaxmark.baselines.binomial import (
    ChoDetection,
    binomial_log_sf,
    binomial_log_sf_table,
    binomial_threshold,
    detection_from_bits,
    log10_pfa_batch,
)
from jaxmark.baselines.cho2007 import (
    ChoExtraction,
    ChoKey,
    ChoParams,
    ChoTrace,
    ChoWarning,
    cho_key,
    default_payload,
)
from jaxmark.baselines.strength import StrengthSearch, find_strength
from jaxmark.mesh.mesh_type import Mesh

__all__ = [
    "METHODS",
    "BaselineMethod",
    "ChoDetection",
    "ChoExtraction",
    "ChoKey",
    "ChoParams",
    "ChoTrace",
    "ChoWarning",
    "StrengthSearch",
    "binomial_log_sf",
    "binomial_log_sf_table",
    "binomial_threshold",
    "cho2007",
    "cho_key",
    "default_payload",
    "detection_from_bits",
    "find_strength",
    "get_method",
    "log10_pfa_batch",
]


@dataclass(frozen=True)
class BaselineMethod:
    """A baseline behind one interface for the harness (see the module docstring).

    ``strength`` is Cho's alpha; ``key`` is a secret, JAX key or :class:`ChoKey`
    (derive once with :func:`cho_key` when the same key is used many times).
    """

    name: str
    params: ChoParams
    multibit: bool = True

    @property
    def strength(self) -> float:
        return self.params.alpha

    def with_strength(self, strength: float) -> BaselineMethod:
        return replace(self, params=replace(self.params, alpha=float(strength)))

    def with_params(self, **changes) -> BaselineMethod:
        return replace(self, params=replace(self.params, **changes))

    def embed(self, mesh: Mesh, key, payload=None, *, return_trace: bool = False):
        return cho2007.embed(mesh, key, payload, self.params, return_trace=return_trace)

    def extract(self, mesh: Mesh, key) -> ChoExtraction:
        return cho2007.extract(mesh, key, self.params)

    def detect(self, mesh: Mesh, key, *, payload=None, pfa: float | None = None) -> ChoDetection:
        return cho2007.detect(mesh, key, self.params, payload=payload, pfa=pfa)

    def detect_many(self, mesh: Mesh, keys, *, pfa: float | None = None) -> list[ChoDetection]:
        return cho2007.detect_many(mesh, keys, self.params, pfa=pfa)

    @staticmethod
    def score(detection: ChoDetection) -> float:
        """Detection score for ROC/EER: ``-log10 P_fa`` (compare jaxmark's
        ``-Detection.log10_pfa_low``)."""
        return -detection.log10_pfa

    def strength_for_mrms(self, mesh: Mesh, key, target_mrms: float, **kwargs) -> float:
        return cho2007.strength_for_mrms(mesh, key, target_mrms, self.params, **kwargs)


METHODS: dict[str, BaselineMethod] = {
    "cho-mean": BaselineMethod("cho-mean", ChoParams(method="mean")),
    "cho-variance": BaselineMethod("cho-variance", ChoParams(method="variance")),
}


def get_method(name: str, **param_overrides) -> BaselineMethod:
    """The adapter for ``name`` ("cho-mean" or "cho-variance"), with ChoParams overrides."""
    if name not in METHODS:
        raise ValueError(f"unknown baseline method {name!r}; choose from {sorted(METHODS)}")
    method = METHODS[name]
    return method.with_params(**param_overrides) if param_overrides else method
