"""jaxmark.scheme: keys, patches and charts, sampling, the lattice, the
closed-loop embedder and the detection statistics (Section IV).

The public names below are re-exported by name and imported on first use (PEP 562),
so that importing one module of the scheme does not import all of it. Deeper names
(the quadrature kernels, the statistics' building blocks) stay in their modules:
:mod:`.params`, :mod:`.keys`, :mod:`.layout`, :mod:`.charts`, :mod:`.sampling`,
:mod:`.analysis`, :mod:`.surface`, :mod:`.lattice`, :mod:`.embedder`,
:mod:`.watermark`, :mod:`.bands`, :mod:`.detection_ratio`, :mod:`.tail`,
:mod:`.gaussian`, :mod:`.roc`, :mod:`.h0_sequences`, :mod:`.batch_detection`.
(``detection_ratio`` is not re-exported: it names a module of the package.)
"""

from typing import TYPE_CHECKING

# name -> the module that defines it
_LAZY = {
    "Params": "jaxmark.scheme.params",
    "KeyStreams": "jaxmark.scheme.keys",
    "as_key": "jaxmark.scheme.keys",
    "degree_order": "jaxmark.scheme.keys",
    "derive_key": "jaxmark.scheme.keys",
    "key_streams": "jaxmark.scheme.keys",
    "n_coefficients": "jaxmark.scheme.keys",
    "watermark_mask": "jaxmark.scheme.keys",
    "watermark_sequence": "jaxmark.scheme.keys",
    "Detection": "jaxmark.scheme.watermark",
    "EmbedTrace": "jaxmark.scheme.watermark",
    "analyzer_for": "jaxmark.scheme.watermark",
    "detect": "jaxmark.scheme.watermark",
    "detection_from_coeffs": "jaxmark.scheme.watermark",
    "embed": "jaxmark.scheme.watermark",
    "Analysis": "jaxmark.scheme.analysis",
    "Analyzer": "jaxmark.scheme.analysis",
    "PatchError": "jaxmark.scheme.analysis",
    "SurfaceAnalysis": "jaxmark.scheme.surface",
    "SurfaceAnalyzer": "jaxmark.scheme.surface",
    "EmbeddingError": "jaxmark.scheme.embedder",
    "closed_loop": "jaxmark.scheme.embedder",
    "ratios": "jaxmark.scheme.embedder",
    "strengths": "jaxmark.scheme.embedder",
    "watermarks": "jaxmark.scheme.embedder",
    "RayCaster": "jaxmark.scheme.layout",
    "draw_candidates": "jaxmark.scheme.layout",
    "Chart": "jaxmark.scheme.charts",
    "build_chart": "jaxmark.scheme.charts",
    "PatchMap": "jaxmark.scheme.sampling",
    "analysed_indices": "jaxmark.scheme.sampling",
    "patch_coefficients": "jaxmark.scheme.sampling",
    "patch_map": "jaxmark.scheme.sampling",
    "embed_coefficients": "jaxmark.scheme.lattice",
    "lattice_point": "jaxmark.scheme.lattice",
    "quantize": "jaxmark.scheme.lattice",
    "band_masks": "jaxmark.scheme.bands",
    "DetectionStats": "jaxmark.scheme.detection_ratio",
    "band_ratio": "jaxmark.scheme.detection_ratio",
    "quantization_residuals": "jaxmark.scheme.detection_ratio",
    "h0_v_moments": "jaxmark.scheme.tail",
    "log_tail_saddlepoint": "jaxmark.scheme.tail",
    "threshold_for_pfa_saddlepoint": "jaxmark.scheme.tail",
    "detection_sigma": "jaxmark.scheme.gaussian",
    "false_alarm_probability": "jaxmark.scheme.gaussian",
    "threshold_for_pfa": "jaxmark.scheme.gaussian",
    "ROC": "jaxmark.scheme.roc",
    "GaussianEER": "jaxmark.scheme.roc",
    "empirical_eer": "jaxmark.scheme.roc",
    "empirical_roc": "jaxmark.scheme.roc",
    "gaussian_eer": "jaxmark.scheme.roc",
    "gaussian_eer_threshold": "jaxmark.scheme.roc",
    "RandomWatermarks": "jaxmark.scheme.h0_sequences",
    "random_watermarks": "jaxmark.scheme.h0_sequences",
    "batch_detection_ratio": "jaxmark.scheme.batch_detection",
}

__all__ = [
    "Analysis",
    "Analyzer",
    "Chart",
    "Detection",
    "DetectionStats",
    "EmbedTrace",
    "EmbeddingError",
    "GaussianEER",
    "KeyStreams",
    "Params",
    "PatchError",
    "PatchMap",
    "ROC",
    "RandomWatermarks",
    "RayCaster",
    "SurfaceAnalysis",
    "SurfaceAnalyzer",
    "analysed_indices",
    "analyzer_for",
    "as_key",
    "band_masks",
    "band_ratio",
    "batch_detection_ratio",
    "build_chart",
    "closed_loop",
    "degree_order",
    "derive_key",
    "detect",
    "detection_from_coeffs",
    "detection_sigma",
    "draw_candidates",
    "embed",
    "embed_coefficients",
    "empirical_eer",
    "empirical_roc",
    "false_alarm_probability",
    "gaussian_eer",
    "gaussian_eer_threshold",
    "h0_v_moments",
    "key_streams",
    "lattice_point",
    "log_tail_saddlepoint",
    "n_coefficients",
    "patch_coefficients",
    "patch_map",
    "quantization_residuals",
    "quantize",
    "random_watermarks",
    "ratios",
    "strengths",
    "threshold_for_pfa",
    "threshold_for_pfa_saddlepoint",
    "watermark_mask",
    "watermark_sequence",
    "watermarks",
]


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # later look-ups skip this function
    return value


def __dir__():
    return sorted(set(globals()) | set(_LAZY))


if TYPE_CHECKING:  # for type checkers and IDEs: the names as they resolve
    from jaxmark.scheme.analysis import Analysis, Analyzer, PatchError  # noqa: F401
    from jaxmark.scheme.bands import band_masks  # noqa: F401
    from jaxmark.scheme.batch_detection import batch_detection_ratio  # noqa: F401
    from jaxmark.scheme.charts import Chart, build_chart  # noqa: F401
    from jaxmark.scheme.detection_ratio import DetectionStats, band_ratio, quantization_residuals  # noqa: F401
    from jaxmark.scheme.embedder import EmbeddingError, closed_loop, ratios, strengths, watermarks  # noqa: F401
    from jaxmark.scheme.gaussian import detection_sigma, false_alarm_probability, threshold_for_pfa  # noqa: F401
    from jaxmark.scheme.h0_sequences import RandomWatermarks, random_watermarks  # noqa: F401
    from jaxmark.scheme.keys import (
        KeyStreams,
        as_key,
        degree_order,
        derive_key,
        key_streams,
        n_coefficients,
        watermark_mask,
        watermark_sequence,
    )  # noqa: F401
    from jaxmark.scheme.lattice import embed_coefficients, lattice_point, quantize  # noqa: F401
    from jaxmark.scheme.layout import RayCaster, draw_candidates  # noqa: F401
    from jaxmark.scheme.params import Params  # noqa: F401
    from jaxmark.scheme.roc import (
        ROC,
        GaussianEER,
        empirical_eer,
        empirical_roc,
        gaussian_eer,
        gaussian_eer_threshold,
    )  # noqa: F401
    from jaxmark.scheme.sampling import PatchMap, analysed_indices, patch_coefficients, patch_map  # noqa: F401
    from jaxmark.scheme.surface import SurfaceAnalysis, SurfaceAnalyzer  # noqa: F401
    from jaxmark.scheme.tail import (
        h0_v_moments,
        log_tail_saddlepoint,
        threshold_for_pfa_saddlepoint,
    )  # noqa: F401
    from jaxmark.scheme.watermark import (
        Detection,
        EmbedTrace,
        analyzer_for,
        detect,
        detection_from_coeffs,
        embed,
    )  # noqa: F401
