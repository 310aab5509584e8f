"""The scheme's parameters as one frozen, hashable dataclass (a static argument, not a
pytree: every field is a constant of the analysis).

Defaults follow the paper where it gives a value (K = 7 patches, N_L = 5,
N_H = 12, c_nm = 0.01) and our measurements where it leaves one open
(``benchmarks/results/``): the focal distance eps = 0.2 of the spheroidal
coordinates after scaling the smoothed mesh to unit largest radius, the
threshold t_min, the distribution of the patch radii L_M, the taper, the
smoothing, and the closed-loop embedder's stopping rule.

The paper also names the reference spheroid's semi-axes alpha and b
(eps = sqrt(alpha^2 - b^2), eqs 1-4). The analysis depends on eps alone: the
coordinates (lambda, phi, u) are those of the confocal family (eq. 3), u is
analysed with its patch mean removed, and a patch maps onto the reference
spheroid by its angles (eqs 32-34). ``alpha`` and ``b`` were options that
changed nothing but a bound on eps; they are gone (dicts and run files that
still carry ``alpha`` load, the key ignored).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, fields, replace

from jaxmark.mesh.smoothing import SmoothingParams


@dataclass(frozen=True)
class Params:
    """Every constant of the scheme.

    Attributes:
        n_patches: K, patches per mark.
        n_low: N_L, the highest degree of the low set L_L (eq. 40).
        n_high: N_H, the highest analysed degree (eq. 41).
        strength: c_nm for every coefficient of the low set (eq. 42).
        strength_high: c_nm for the high set (None: same as ``strength``).
        strengths_by_degree: c_n for each degree n = 0..N_H (overrides ``strength``
            and ``strength_high``; what ``jaxmark.tune`` produces).
        t_min: embedding threshold (eq. 42), in units of the unit-radius mesh.
        eps: the focal distance of the oblate spheroidal (Jacobi) coordinates,
            eqs 3-10, in units of the unit-radius smoothed mesh; 0 < eps < 1.
        radius_min, radius_max: L_M is drawn uniformly in this range, in units of
            sqrt(A / (pi K)), A the area of the smoothed normalized mesh (the radius
            of K equal discs that would cover it), so that K patches fit on thin
            shapes (horse) and fat ones (igea) alike.
        taper: width of the cos^2 taper at the patch border, as a fraction of L_M.
        min_centre_separation: a candidate patch whose centre is closer to an
            accepted one than this fraction of the sum of their radii is skipped
            (heavily overlapping patches make the joint embedding ill-conditioned).
        fold_ratio: a candidate patch is rejected when a face inside it has a
            parameter-plane area below this fraction of its surface area (a
            folded or crushed chart).
        surface_fold_ratio: with ``analysis="surface"``, a candidate is skipped when
            the reversed part of its region's chart image weighs more than this
            fraction of the rest (another sheet, or the surface turning over),
            measured in chart cells of L_M / 8 so that folds of single triangles
            (noise on a fine mesh) cancel (:mod:`jaxmark.scheme.surface.charts`).
        min_coherence: a candidate is skipped when the vector area of the surface
            in its Gaussian window, |int w n dA| / (2 pi s^2) (1 for a plane), is
            below this (two sheets, a thin part or a fold in the window;
            ``analysis="surface"``).
        min_patches: the fewest patches an embedding accepts (None: half of K, rounded
            up). Where the layout places fewer than K but at least this many (a thin
            or small shape on which the key's candidates run out), the mark goes into
            those; with fewer, ``embed`` refuses. Detection uses whatever is placed.
            A mesh that places K is embedded as before.
        n_candidates: candidate patches drawn from the key, tried in order until K
            are placed. The draws are prefix-stable (the first 128 of 256 are the
            128 drawn alone), so more candidates change only a key that placed
            fewer than K: on the zoo's genus-2 surface one key in ten placed 6 of
            7 within 128 (its 7th came at candidate 146).
        analysis: "smoothed" (the paper's: a smoothed copy of the mesh, heat-geodesic
            charts; tied to the connectivity) or "surface" (a function of the
            surface, for any tessellation: :mod:`jaxmark.scheme.surface`).
        smoothing: how the analysis copy is smoothed.
        heat_time: the heat method's time step t on the unit-radius smoothed mesh
            (None: libigl's default, the squared mean edge length, which depends
            on the mesh's resolution).
        max_iterations: closed-loop embedding iterations at most.
        target_ratio: the embedder stops once the blind re-analysis gives
            D_L and D_H at least this.
        anderson_memory: history of the Anderson-accelerated loop (0: plain).
        pfa: the false-alarm rate at which ``detect`` decides (on D_L).
        detector: ``"ratio"`` (the paper's D_L, the default) or ``"weighted"``
            (D_L's votes weighed by their reliability under vertex noise,
            :mod:`jaxmark.scheme.reliability`; smoothed analysis only).
        reliability_noise: the per-vertex noise s in u that the weighted detector
            assumes, in units of the unit-radius mesh (None: estimated blindly from
            the suspect, :func:`jaxmark.scheme.reliability.noise_scale`).
        lattice_floor: u0, the smallest cell of the lattice, in the units of the
            coefficients (like t_min): 0 (the default) is the paper's relative
            lattice; u0 > 0 compands every low-band coefficient so that its cell
            is never narrower than about 2 c u0 and t_min leaves none out
            (:mod:`jaxmark.scheme.companding`; needs strengths <= 0.5).
        lattice_ceiling: U1, the widest cell of the lattice (in u, about 2 c U1), in
            the units of the coefficients: 0 (the default) is the paper's relative
            lattice; U1 > 0 compands every low-band coefficient above U1 so that its
            cell stops growing with |u| there, and caps D_L's weights at U1
            (:mod:`jaxmark.scheme.companding`). With ``lattice_floor`` too it must exceed
            u0, and caps the floor's cells above U1.
        high_band: embed the high set L_H too (the paper's D_H). False aims the
            embedding at the low set only, which ``detect`` decides on: D_H is then
            at chance, and the distortion the high set cost (18-27% of the MRMS on
            the bunny and the fandisk, ``docs/design.md``) is left for the low set.
        compensation: alpha in (0, 1], distortion compensation (the scalar Costa
            scheme): each coefficient moves only this fraction of the way to its
            lattice point, in the lattice's own (logarithmic, companded) scale. 1 is
            the paper's rule. At alpha < 1 a lattice c / alpha wide costs about the
            distortion of c at alpha = 1 and leaves a residual of (1 - alpha) of a
            cell: the no-attack D_L is below 1, and more of the cell is margin for
            the attack (:func:`jaxmark.scheme.companding.embed_rule`). The detector
            is unchanged.
        layout_forks: with ``analysis="surface"``, how many of the layout's marginal
            accept/reject decisions (a candidate whose fold share, window coherence,
            incidence or separation lies near its threshold) ``detect`` also tries the
            other way, one at a time, each a layout of its own; it reports the best
            layout's D_L with its false-alarm probability multiplied by the number of
            layouts tried (:mod:`jaxmark.scheme.surface.forks`). 0 (the default) is
            one layout, bit for bit as before. Embedding is unchanged.
    """

    n_patches: int = 7
    n_low: int = 5
    n_high: int = 12
    strength: float = 0.01
    strength_high: float | None = None
    strengths_by_degree: tuple[float, ...] | None = None
    t_min: float = 0.001
    eps: float = 0.2
    radius_min: float = 0.6
    radius_max: float = 0.9
    taper: float = 0.1
    min_centre_separation: float = 0.75
    fold_ratio: float = 0.05
    surface_fold_ratio: float = 0.01
    min_coherence: float = 0.5
    n_candidates: int = 256
    min_patches: int | None = None
    analysis: str = "smoothed"
    smoothing: SmoothingParams = field(default_factory=SmoothingParams)
    heat_time: float | None = None
    max_iterations: int = 12
    target_ratio: float = 0.9995
    anderson_memory: int = 4
    pfa: float = 1e-9
    detector: str = "ratio"
    reliability_noise: float | None = None
    lattice_floor: float = 0.0
    lattice_ceiling: float = 0.0
    high_band: bool = True
    compensation: float = 1.0
    layout_forks: int = 0

    def __post_init__(self):
        def bad(name, why):
            raise ValueError(f"parameter {name}={getattr(self, name)!r}: {why}")

        if not (isinstance(self.n_patches, int) and self.n_patches >= 1):
            bad("n_patches", "must be a positive integer")
        if not (isinstance(self.n_low, int) and 1 <= self.n_low):
            bad("n_low", "must be an integer >= 1")
        if not (isinstance(self.n_high, int) and self.n_high >= self.n_low):
            bad("n_high", "must be an integer >= n_low")
        if not 0.0 < self.strength < 1.0:
            bad("strength", "must lie in (0, 1)")
        if self.strength_high is not None and not 0.0 < self.strength_high < 1.0:
            bad("strength_high", "must lie in (0, 1)")
        if self.strengths_by_degree is not None and (
            len(self.strengths_by_degree) != self.n_high + 1
            or not all(0.0 < c < 1.0 for c in self.strengths_by_degree)
        ):
            bad("strengths_by_degree", "needs n_high + 1 values in (0, 1), index = degree n")
        if not self.t_min > 0:
            bad("t_min", "must be > 0")
        if not 0 < self.eps < 1:
            bad("eps", "need 0 < eps < 1")
        if not 0 < self.radius_min <= self.radius_max:
            bad("radius_min", "need 0 < radius_min <= radius_max")
        if not 0 < self.taper < 1:
            bad("taper", "must lie in (0, 1)")
        if not 0 < self.pfa < 1:
            bad("pfa", "must lie in (0, 1)")
        if self.analysis not in ("smoothed", "surface"):
            bad("analysis", "must be 'smoothed' or 'surface'")
        if self.detector not in ("ratio", "weighted"):
            bad("detector", "must be 'ratio' or 'weighted'")
        if self.detector == "weighted" and self.analysis != "smoothed":
            bad("detector", "the weighted detector is implemented for analysis='smoothed'")
        if self.reliability_noise is not None and not self.reliability_noise > 0:
            bad("reliability_noise", "must be > 0 or None")
        if not (math.isfinite(self.lattice_floor) and self.lattice_floor >= 0):
            bad("lattice_floor", "must be a finite number >= 0")
        if self.lattice_floor > 0:
            top = max(self.strengths_by_degree or (self.strength, self.c_high))
            if top > 0.5:
                bad("lattice_floor", f"needs strengths <= 0.5 (the largest is {top:g})")
            if self.detector == "weighted":
                bad("detector", "the weighted detector needs the paper's lattice (lattice_floor=0)")
        if not (math.isfinite(self.lattice_ceiling) and self.lattice_ceiling >= 0):
            bad("lattice_ceiling", "must be a finite number >= 0")
        if self.lattice_ceiling > 0:
            if self.lattice_floor > 0 and not self.lattice_ceiling > self.lattice_floor:
                bad("lattice_ceiling", f"must exceed lattice_floor ({self.lattice_floor:g})")
            if not self.lattice_ceiling > self.t_min:
                bad("lattice_ceiling", f"must exceed t_min ({self.t_min:g})")
            if self.compensation != 1.0:
                bad("lattice_ceiling", "distortion compensation with a ceiling is not supported")
            if self.detector == "weighted":
                bad("detector", "the weighted detector needs lattice_ceiling=0")
        if not isinstance(self.high_band, bool):
            bad("high_band", "must be True or False")
        if not 0.0 < self.compensation <= 1.0:
            bad("compensation", "must lie in (0, 1]")
        if not (isinstance(self.layout_forks, int) and 0 <= self.layout_forks <= 16):
            bad("layout_forks", "must be an integer from 0 to 16")
        if self.layout_forks and self.analysis != "surface":
            bad("layout_forks", "layout forks need analysis='surface'")
        if self.n_candidates < self.n_patches:
            bad("n_candidates", "must be >= n_patches")
        if self.min_patches is not None and not (
            isinstance(self.min_patches, int) and 1 <= self.min_patches <= self.n_patches
        ):
            bad("min_patches", "must be None or an integer from 1 to n_patches")

    @property
    def patches_needed(self) -> int:
        """The fewest patches an embedding accepts (``min_patches``, or ceil(K / 2))."""
        return -(-self.n_patches // 2) if self.min_patches is None else self.min_patches

    @property
    def c_high(self) -> float:
        return self.strength if self.strength_high is None else self.strength_high

    def replace(self, **changes) -> Params:
        return replace(self, **changes)

    def to_dict(self) -> dict:
        """The parameters as a JSON-ready dict (``smoothing`` a nested dict, tuples kept)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, d: Mapping) -> Params:
        """The inverse of :meth:`to_dict`, also of its JSON text (lists become tuples).

        Keys that name no field are ignored (files written by other versions).
        """
        names = {f.name for f in fields(cls)}
        kw = {k: tuple(v) if isinstance(v, list) else v for k, v in d.items() if k in names}
        if isinstance(kw.get("smoothing"), Mapping):
            kw["smoothing"] = SmoothingParams(**kw["smoothing"])
        return cls(**kw)
