"""Equal-distortion comparisons: the strength of any method that gives a requested MRMS.

Konstantinides et al. (TMM 2009, Table III) compare methods at equal distortion, MRMS
0.41e-4 on the bunny. :func:`find_strength` finds that operating point for any method
given as a callable ``embed(strength) -> Mesh``, for example

    find_strength(mesh, 0.41e-4, lambda a: cho2007.embed(mesh, key, None, p.replace(alpha=a)),
                  lo=1e-4, hi=0.05, hi_limit=0.49)
    find_strength(mesh, 0.41e-4, lambda c: jaxmark.embed(mesh, key, params.replace(strength=c)),
                  lo=1e-4, hi=0.01, hi_limit=0.99)

MRMS is :func:`jaxmark.metrics.mrms` of the original against the marked mesh, with a fixed
sampling seed, so the function being searched is deterministic. It is assumed
non-decreasing in the strength (more strength, more distortion); the search brackets the
target in ``[lo, hi_limit]`` (growing ``hi`` geometrically up to ``hi_limit``), then
bisects, on a log scale while ``lo > 0``, until the MRMS is within ``rtol`` of the
target or ``max_iter`` embeddings are spent, and returns the evaluated strength whose
MRMS is closest to the target.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from jaxmark.mesh.mesh_type import Mesh
from jaxmark.metrics import mrms

__all__ = ["StrengthSearch", "find_strength"]


@dataclass(frozen=True)
class StrengthSearch:
    """Result of :func:`find_strength`.

    Attributes:
        strength: the evaluated strength whose MRMS is closest to the target.
        mrms: its MRMS.
        target: the requested MRMS.
        converged: ``|mrms - target| <= rtol * target``.
        evaluations: embeddings made.
        history: ``((strength, mrms), ...)`` in evaluation order.
    """

    strength: float
    mrms: float
    target: float
    converged: bool
    evaluations: int
    history: tuple[tuple[float, float], ...]

    @property
    def relative_error(self) -> float:
        return abs(self.mrms - self.target) / self.target


def find_strength(
    mesh: Mesh,
    target_mrms: float,
    embed: Callable[[float], Mesh],
    *,
    lo: float,
    hi: float,
    hi_limit: float | None = None,
    rtol: float = 0.02,
    max_iter: int = 30,
    n_samples: int = 100_000,
    seed: int = 0,
    grow: float = 2.0,
    on_unreachable: str = "raise",
) -> StrengthSearch:
    """Bisection for the strength ``s`` with ``mrms(mesh, embed(s)) = target_mrms``.

    Args:
        mesh: the original mesh (a :class:`jaxmark.Mesh`; its bounding box normalises).
        target_mrms: the requested MRMS, > 0.
        embed: ``strength -> marked Mesh`` (same kind of surface as ``mesh``).
        lo, hi: initial bracket, ``0 <= lo < hi``; ``lo`` is also the smallest strength
            tried (a method whose MRMS does not fall to 0 with the strength, such as Cho's,
            has a floor there).
        hi_limit: largest strength the method accepts (``hi`` grows up to it); None: no
            limit other than 2^20 times the first ``hi``.
        rtol: relative tolerance on the MRMS.
        max_iter: most embeddings, bracketing included.
        n_samples, seed: Metro sampling of :func:`jaxmark.metrics.mrms`.
        grow: factor by which ``hi`` grows while its MRMS is below the target.
        on_unreachable: "raise" (default) or "closest": when the target lies outside
            the MRMS range of ``[lo, hi_limit]``, return the end of the range reached
            (``converged=False``) instead of raising; for a method with a distortion
            floor that is its weakest possible mark.

    Raises:
        ValueError: (one line) bad arguments, or the target is out of reach in
            ``[lo, hi_limit]`` (the message gives the MRMS at the end of the range).
    """
    if not isinstance(mesh, Mesh):
        raise TypeError(f"expected a jaxmark.Mesh, got {type(mesh).__name__}")
    target = float(target_mrms)
    if not (math.isfinite(target) and target > 0):
        raise ValueError(f"target_mrms must be a positive number, got {target_mrms!r}")
    if not callable(embed):
        raise TypeError("embed must be a callable strength -> Mesh")
    lo, hi = float(lo), float(hi)
    if not (0 <= lo < hi and math.isfinite(hi)):
        raise ValueError(f"need 0 <= lo < hi, got lo={lo}, hi={hi}")
    limit = hi * 2.0**20 if hi_limit is None else float(hi_limit)
    if not limit >= hi:
        raise ValueError(f"hi_limit must be >= hi, got hi_limit={limit}, hi={hi}")
    if not 0 < rtol < 1:
        raise ValueError(f"rtol must lie in (0, 1), got {rtol}")
    if not (isinstance(max_iter, int) and max_iter >= 2):
        raise ValueError(f"max_iter must be an int >= 2, got {max_iter!r}")
    if not grow > 1:
        raise ValueError(f"grow must be > 1, got {grow}")
    if on_unreachable not in ("raise", "closest"):
        raise ValueError(f"on_unreachable must be 'raise' or 'closest', got {on_unreachable!r}")

    va, fa = np.asarray(mesh.vertices), np.asarray(mesh.faces)
    history: list[tuple[float, float]] = []

    seen: dict[float, float] = {}

    def f(s: float) -> float:
        if s in seen:
            return seen[s]
        marked = embed(s)
        if not isinstance(marked, Mesh):
            raise TypeError(f"embed must return a jaxmark.Mesh, got {type(marked).__name__}")
        d = mrms(va, fa, marked.vertices, marked.faces, n_samples=n_samples, seed=seed)
        history.append((float(s), float(d)))
        seen[s] = float(d)
        return float(d)

    def done(d: float) -> bool:
        return abs(d - target) <= rtol * target

    def result() -> StrengthSearch:
        s, d = min(history, key=lambda h: abs(h[1] - target))
        return StrengthSearch(s, d, target, done(d), len(history), tuple(history))

    d_hi = f(hi)
    while d_hi < target and not done(d_hi):
        if len(history) >= max_iter:
            raise ValueError(f"target MRMS {target:.4g} not bracketed in {max_iter} embeddings")
        if hi >= limit:
            if on_unreachable == "closest":
                return result()
            raise ValueError(
                f"target MRMS {target:.4g} out of reach: MRMS {d_hi:.4g} at strength "
                f"{hi:.4g} (the limit is {limit:.4g})"
            )
        lo, hi = hi, min(limit, hi * grow)
        d_hi = f(hi)
    if done(d_hi):
        return result()
    if lo > 0:
        d_lo = f(lo)
        if done(d_lo):
            return result()
        if d_lo > target:
            if on_unreachable == "closest":
                return result()
            raise ValueError(
                f"target MRMS {target:.4g} out of reach: MRMS {d_lo:.4g} already at the "
                f"smallest strength {lo:.4g}"
            )
    while len(history) < max_iter:
        mid = math.sqrt(lo * hi) if lo > 0 else 0.5 * hi
        d = f(mid)
        if done(d):
            break
        if d < target:
            lo = mid
        else:
            hi = mid
    return result()
