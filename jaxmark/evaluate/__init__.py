"""jaxmark.evaluate: the evaluation harness of the paper's Tables I and II.

* :mod:`.methods`: the :class:`~.methods.Method` protocol (embed, detect, detect
  many keys, score a batch) and its adapters, the spheroidal scheme and the Cho
  baselines;
* :mod:`.trials`: the jobs (one embedding; one attack trial with its H1 and
  H0 detections), one runner of each for every method;
* :mod:`.seeds`: how the jobs' seeds and keys are derived;
* :mod:`.store`: the JSON-lines record file that makes runs resumable;
* :mod:`.runner`: planning and the run (:func:`run_evaluation`), with
  :mod:`.config` (:class:`EvalConfig`), :mod:`.backends` (inline, process
  pool, Dask), :mod:`.files` (run.json, the cache of marked meshes) and
  :mod:`.report` (the output files);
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
