"""jaxmark.evaluate: the evaluation harness of the paper's Tables I and II.

* :mod:`.trials`: the jobs (one embedding; one attack trial with its H1 and
  H0 detections) and how their seeds and keys are derived;
* :mod:`.store`: the JSON-lines record file that makes runs resumable;
* :mod:`.runner`: planning, the inline / process-pool / Dask backends, the
  output files (:func:`run_evaluation`);
* :mod:`.summary`: EER (Gaussian fit, log space), empirical ROC, analytic
  Pfa against the measured rate, per (mesh, attack) cell;
* :mod:`.tables`: the Markdown tables, with the paper's figures;
* :mod:`.plots`: ROC curves and histograms (matplotlib, optional).

From the command line: ``jaxmark evaluate --meshes a.obj,b.ply --attacks
paper --trials N --wrong-keys M --out DIR [--method spheroidal,cho-mean,cho-variance]``:
the spheroidal scheme (default) and the baselines of :mod:`jaxmark.baselines`
through the same protocol (``EvalConfig.methods``).
"""

from jaxmark.evaluate.runner import (
    EvalConfig,
    EvalError,
    RunResult,
    resolve_baselines,
    run_evaluation,
)
from jaxmark.evaluate.store import RecordStore, StoreError
from jaxmark.evaluate.trials import Settings, resolve_attacks

__all__ = [
    "EvalConfig",
    "EvalError",
    "RecordStore",
    "RunResult",
    "Settings",
    "StoreError",
    "resolve_attacks",
    "resolve_baselines",
    "run_evaluation",
]
