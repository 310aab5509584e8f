"""jaxmark.scheme: keys, patches and charts, sampling, the lattice, the
closed-loop embedder and the detection statistics (Section IV).

The public names below are re-exported by name and imported on first use (PEP 562),
so that importing one module of the scheme does not import all of it. Deeper names
(the quadrature kernels, the statistics' building blocks) stay in their modules:
:mod:`.params`, :mod:`.keys`, :mod:`.layout`, :mod:`.charts`, :mod:`.sampling`,
:mod:`.analysis`, :mod:`.surface`, :mod:`.lattice`, :mod:`.companding`, :mod:`.embedder`,
:mod:`.watermark`, :mod:`.bands`, :mod:`.detection_ratio`, :mod:`.tail`,
:mod:`.gaussian`, :mod:`.roc`, :mod:`.h0_sequences`, :mod:`.batch_detection`.
(``detection_ratio`` is not re-exported: it names a module of the package.)
"""

from jaxmark._lazy import lazy_exports

# the public names, by the module that defines them
_EXPORTS = {
    ".params": ("Params",),
    ".keys": (
        "KeyStreams",
        "as_key",
        "degree_order",
        "derive_key",
        "full_layout",
        "key_streams",
        "n_coefficients",
        "watermark_mask",
        "watermark_sequence",
    ),
    ".watermark": (
        "Detection",
        "EmbedTrace",
        "analyzer_for",
        "detect",
        "detection_from_coeffs",
        "embed",
        "forked_detection",
    ),
    ".analysis": ("Analysis", "Analyzer", "PatchError"),
    ".surface": ("SurfaceAnalysis", "SurfaceAnalyzer", "fork_analyses"),
    ".embedder": ("EmbeddingError", "closed_loop", "ratios", "strengths", "watermarks"),
    ".layout": ("RayCaster", "draw_candidates"),
    ".charts": ("Chart", "build_chart"),
    ".sampling": ("PatchMap", "analysed_indices", "patch_coefficients", "patch_map"),
    ".lattice": ("embed_coefficients", "lattice_point", "quantize"),
    ".companding": ("detector_coefficients", "embed_rule"),
    ".bands": ("band_masks",),
    ".detection_ratio": ("DetectionStats", "band_ratio", "quantization_residuals"),
    ".tail": ("h0_v_moments", "log_tail_saddlepoint", "threshold_for_pfa_saddlepoint"),
    ".gaussian": ("detection_sigma", "false_alarm_probability", "threshold_for_pfa"),
    ".roc": (
        "ROC",
        "GaussianEER",
        "empirical_eer",
        "empirical_roc",
        "gaussian_eer",
        "gaussian_eer_threshold",
    ),
    ".h0_sequences": ("RandomWatermarks", "random_watermarks"),
    ".batch_detection": ("batch_detection_ratio",),
}
_LAZY = {name: __name__ + module for module, names in _EXPORTS.items() for name in names}

__all__ = sorted(_LAZY)
__getattr__, __dir__ = lazy_exports(__name__, _LAZY)
