"""Blind detection statistics (paper eqs 54-71, Appendices A and C): the public façade.

The statistics live in one module per concept; this module re-exports their public
names so that ``jaxmark.scheme.statistics`` keeps working:

* :mod:`.detection_ratio`: D_L, D_H (eq. 59) and their false-alarm probabilities;
* :mod:`.bands`: the degree bands L_L and L_H (eqs 40-41);
* :mod:`.gaussian`: the paper's Gaussian H0 model and its thresholds (App. C);
* :mod:`.tail`: the saddlepoint H0 tail the detector states, and its thresholds;
* :mod:`.normal`: the normal log-CDF, exact far into the tail;
* :mod:`.roc`: Gaussian-fit and empirical EER, the ROC;
* :mod:`.h0_sequences`: random watermark sequences for the H0 protocol;
* :mod:`.batch_detection`: D_L, D_H of many sequences in one jitted call.
"""

from __future__ import annotations

from jaxmark.scheme.bands import band_masks
from jaxmark.scheme.batch_detection import batch_detection_ratio
from jaxmark.scheme.detection_ratio import DetectionStats, detection_ratio, quantization_residuals
from jaxmark.scheme.gaussian import (
    detection_sigma,
    false_alarm_probability,
    log10_false_alarm_probability,
    threshold_for_log10_pfa,
    threshold_for_pfa,
)
from jaxmark.scheme.h0_sequences import RandomWatermarks, random_watermarks
from jaxmark.scheme.normal import log_ndtr
from jaxmark.scheme.roc import (
    ROC,
    GaussianEER,
    empirical_eer,
    empirical_roc,
    gaussian_eer,
    gaussian_eer_threshold,
)
from jaxmark.scheme.tail import h0_v_moments, log_tail_saddlepoint, threshold_for_pfa_saddlepoint

__all__ = [
    "DetectionStats",
    "GaussianEER",
    "ROC",
    "RandomWatermarks",
    "quantization_residuals",
    "log_ndtr",
    "band_masks",
    "detection_ratio",
    "detection_sigma",
    "false_alarm_probability",
    "log10_false_alarm_probability",
    "threshold_for_pfa",
    "threshold_for_log10_pfa",
    "log_tail_saddlepoint",
    "threshold_for_pfa_saddlepoint",
    "h0_v_moments",
    "gaussian_eer",
    "gaussian_eer_threshold",
    "empirical_roc",
    "empirical_eer",
    "random_watermarks",
    "batch_detection_ratio",
]
