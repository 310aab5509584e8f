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

from jaxmark._lazy import lazy_exports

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

__all__ = sorted(_LAZY)
__getattr__, __dir__ = lazy_exports(__name__, _LAZY)
