"""The analysis as a function of the surface (``Params(analysis="surface")``):
a volume-moment frame, patch frames from area integrals, charts that follow the
surface's curvature, and quadrature at each point's own position."""

from jaxmark.scheme.surface.analysis import SurfaceAnalysis, SurfaceAnalyzer
from jaxmark.scheme.surface.forks import fork_analyses

__all__ = ["SurfaceAnalysis", "SurfaceAnalyzer", "fork_analyses"]
