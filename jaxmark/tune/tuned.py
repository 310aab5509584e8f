"""The tuner's result: :class:`TunedStrengths`, the Params it gives and its JSON file."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np

from jaxmark.scheme.params import Params
from jaxmark.spheroidal.legendre import degrees_orders

__all__ = ["FORMAT", "TunedStrengths"]

FORMAT = "jaxmark.tune.strengths/1"


@dataclasses.dataclass(frozen=True)
class TunedStrengths:
    """Tuned c_n for n = 0..N_H (entry 0 is never used: (0, 0) is not watermarked).

    ``params(base)`` gives the Params that ``embed`` and ``detect`` take: for
    granularity "band" its ``strength``/``strength_high``; for "degree" its
    ``strengths_by_degree``. ``save``/``load``: JSON.
    """

    strengths_by_degree: tuple
    n_low: int
    n_high: int
    granularity: str = "degree"
    budget: float = float("nan")
    expected_proxy: float = float("nan")
    base_params: dict | None = None
    info: dict = dataclasses.field(default_factory=dict)

    def __post_init__(self):
        c = self.strengths_by_degree
        if len(c) != self.n_high + 1:
            raise ValueError(f"need {self.n_high + 1} strengths (n = 0..N_H), got {len(c)}")
        if not all(0.0 < float(v) < 1.0 for v in c):
            raise ValueError("every strength must lie in (0, 1)")

    # -- what the scheme takes -----------------------------------------
    def strengths(self) -> np.ndarray:
        """c_nm for every flat coefficient index ((N_H + 1)^2,), like embedder.strengths."""
        n, _ = degrees_orders(self.n_high)
        return np.asarray(self.strengths_by_degree, dtype=np.float64)[n]

    def overrides(self) -> dict:
        """The Params fields to set: band -> strength(/strength_high); degree ->
        strengths_by_degree."""
        c = self.strengths_by_degree
        if self.granularity == "band":
            return {"strength": float(c[1]), "strength_high": float(c[-1])}
        return {"strengths_by_degree": tuple(float(v) for v in c)}

    def params(self, base: Params | None = None) -> Params:
        """The Params with these strengths (``base``: the saved base params, else defaults)."""
        if base is None:
            base = Params.from_dict(self.base_params) if self.base_params else Params()
        if (base.n_low, base.n_high) != (self.n_low, self.n_high):
            raise ValueError(
                f"tuned for N_L={self.n_low}, N_H={self.n_high}; params have "
                f"N_L={base.n_low}, N_H={base.n_high}"
            )
        return base.replace(**self.overrides())

    def scaled(self, factor: float, degrees=None) -> TunedStrengths:
        """The same shape scaled by ``factor`` (on ``degrees``, default the low band)."""
        c = np.array(self.strengths_by_degree, dtype=np.float64)
        idx = np.arange(1, self.n_low + 1) if degrees is None else np.asarray(degrees)
        c[idx] *= factor
        return dataclasses.replace(self, strengths_by_degree=tuple(float(v) for v in c))

    # -- JSON ---------------------------------------------------------------
    def to_json(self) -> str:
        d = dataclasses.asdict(self)
        d["strengths_by_degree"] = list(d["strengths_by_degree"])
        return json.dumps({"format": FORMAT, **d}, indent=1, default=_json_default)

    @classmethod
    def from_json(cls, text: str) -> TunedStrengths:
        d = json.loads(text)
        fmt = d.pop("format", None)
        if fmt != FORMAT:
            raise ValueError(f"not a {FORMAT} file (format {fmt!r})")
        d["strengths_by_degree"] = tuple(float(v) for v in d["strengths_by_degree"])
        names = {f.name for f in dataclasses.fields(cls)}
        return cls(**{k: v for k, v in d.items() if k in names})

    def save(self, path) -> Path:
        path = Path(path)
        tmp = path.with_name(path.name + ".tmp")
        tmp.write_text(self.to_json() + "\n", encoding="utf-8")
        tmp.replace(path)
        return path

    @classmethod
    def load(cls, path) -> TunedStrengths:
        return cls.from_json(Path(path).read_text(encoding="utf-8"))


def _json_default(o):
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"cannot write {type(o).__name__} to JSON")
