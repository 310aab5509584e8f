"""PNG figures of an evaluation (matplotlib, an optional dependency).

* ``roc_<mesh>.png``: ROC curves, one per attack: log10 Pfr against log10 Pfa
  of the Gaussian fits (the curve whose crossing with the diagonal is the
  Table I EER), with the empirical ROC points where both rates are nonzero.
* ``hist_<mesh>.png``: histograms of D_L under H1, under H0 with full wrong
  keys (and the unmarked mesh) and under the batch H0, each with its fitted
  Gaussian, one panel per attack (the paper's Fig. 8).
* ``pfa_threshold.png``: Pfa(T) against the threshold T, one curve per mesh,
  pooled over the attacks' batch H0, the measured survivor function beside the
  Gaussian fit (the paper's Fig. 9).

Figures are built on ``matplotlib.figure.Figure`` (no pyplot, no global
state, no display needed). :func:`write_plots` raises ImportError when
matplotlib is missing; the runner then skips the plots with a message.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from jaxmark.evaluate.summary import CellData
from jaxmark.evaluate.tables import attack_label, mesh_heading, mesh_order

__all__ = ["plot_histograms", "plot_pfa_threshold", "plot_roc", "write_plots"]

_LN10 = math.log(10.0)


def _figure(**kw):
    from matplotlib.figure import Figure

    return Figure(**kw)


def _fit(x: np.ndarray):
    f = x[np.isfinite(x)]
    if f.size < 2:
        return None
    s = float(f.std(ddof=1))
    return float(f.mean()), s if s > 0 else None


def _log10_ndtr(x):
    """log10 Phi(x) (scipy's log_ndtr: accurate far into the tail, no JAX compile)."""
    from scipy.special import log_ndtr

    return log_ndtr(np.asarray(x, float)) / _LN10


def gaussian_roc(h0: np.ndarray, h1: np.ndarray, n: int = 400):
    """``(log10 Pfa, log10 Pfr)`` (n,) of the Gaussian fits over thresholds between the means.

    Returns None when either sample has fewer than 2 finite values or no spread.
    """
    f0, f1 = _fit(h0), _fit(h1)
    if f0 is None or f1 is None or f0[1] is None or f1[1] is None:
        return None
    (m0, s0), (m1, s1) = f0, f1
    lo, hi = min(m0, m1) - 3 * s0, max(m0, m1) + 3 * s1
    t = np.linspace(lo, hi, n)
    return _log10_ndtr(-(t - m0) / s0), _log10_ndtr((t - m1) / s1)


def plot_roc(cells: dict, mesh: str, path: Path, h0: str = "full") -> Path:
    """ROC curves of every attack on ``mesh`` (``cells``: (mesh, attack) -> CellData)."""
    fig = _figure(figsize=(6.4, 5.6))
    ax = fig.add_subplot()
    lowest = -1.0
    for (m, attack), cell in cells.items():
        if m != mesh or not cell.trials:
            continue
        d0, _ = cell.sample(h0)
        curve = gaussian_roc(d0, cell.h1)
        label = attack_label(attack)
        if curve is not None:
            lines = ax.plot(curve[0], curve[1], lw=1.2, label=label)
            lowest = min(lowest, float(np.min(np.maximum(curve[0], -60))))
            colour = lines[0].get_color()
        else:
            colour = None
        from jaxmark.scheme.roc import empirical_roc

        f0 = np.where(np.isfinite(d0), d0, -1.0)
        f1 = np.where(np.isfinite(cell.h1), cell.h1, -1.0)
        if f0.size and f1.size:
            roc = empirical_roc(f0, f1)
            pfa, pfr = np.asarray(roc.pfa), np.asarray(roc.pfr)
            ok = (pfa > 0) & (pfr > 0)
            if ok.any():
                ax.plot(np.log10(pfa[ok]), np.log10(pfr[ok]), "o", ms=3, color=colour,
                        label=None if curve is not None else label)  # fmt: skip
    lowest = max(lowest, -60.0)
    ax.plot([lowest, 0], [lowest, 0], "k:", lw=0.8, label="Pfa = Pfr (EER)")
    ax.set_xlim(lowest, 0.05)
    ax.set_ylim(lowest, 0.05)
    ax.set_xlabel("log10 Pfa (false alarm)")
    ax.set_ylabel("log10 Pfr (false rejection)")
    ax.set_title(f"{mesh_heading(mesh)}: ROC of D_L (lines: Gaussian fits; dots: measured)")
    ax.legend(fontsize=7, loc="lower left")
    fig.savefig(path, dpi=110)
    return path


def _gauss_pdf(t, m, s):
    return np.exp(-0.5 * ((t - m) / s) ** 2) / (s * math.sqrt(2 * math.pi))


def plot_histograms(cells: dict, mesh: str, path: Path) -> Path:
    """Histograms of D_L under H1 and both H0 with fitted Gaussians, one panel per attack."""
    items = [(a, c) for (m, a), c in cells.items() if m == mesh and c.trials]
    n = max(len(items), 1)
    cols = min(3, n)
    rows = -(-n // cols)
    fig = _figure(figsize=(4.2 * cols, 3.0 * rows), layout="constrained")
    t = np.linspace(0.0, 1.0, 501)
    bins = np.linspace(0.0, 1.0, 101)
    for i, (attack, cell) in enumerate(items):
        ax = fig.add_subplot(rows, cols, i + 1)
        top = 0.0
        for data, name, colour in ((cell.full, "H0 wrong keys", "tab:blue"),
                                   (cell.batch, "H0 batch", "tab:green"),
                                   (cell.h1, "H1", "tab:red")):  # fmt: skip
            f = data[np.isfinite(data)]
            if f.size == 0:
                continue
            dens, _, _ = ax.hist(
                f, bins=bins, density=True, alpha=0.35, color=colour, label=f"{name} ({f.size})"
            )
            if name != "H1":
                top = max(top, float(dens.max()))
            fit = _fit(data)
            if fit is not None and fit[1] is not None:
                m, s = fit
                ax.plot(t, _gauss_pdf(t, m, s), color=colour, lw=1,
                        label=f"N({m:.3f}, {s:.3g}²)")  # fmt: skip
        if top > 0:  # linear pdf scale set by H0; a narrow H1 peak is clipped
            ax.set_ylim(0, 1.6 * top)
        ax.set_title(attack_label(attack), fontsize=9)
        ax.set_xlabel("D_L", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.legend(fontsize=6)
    fig.suptitle(f"{mesh_heading(mesh)}: pdf of D_L under H0 and H1, fitted Gaussians (Fig. 8)")
    fig.savefig(path, dpi=100)
    return path


def plot_pfa_threshold(cells: dict, meshes, path: Path) -> Path:
    """Pfa(T) against T per mesh: measured survivor of the pooled batch H0 and its fit."""
    fig = _figure(figsize=(6.4, 4.8))
    ax = fig.add_subplot()
    t = np.linspace(0.3, 1.0, 701)
    for mesh in meshes:
        pooled = [c.batch for (m, _), c in cells.items() if m == mesh and c.trials]
        if not pooled:
            continue
        d = np.concatenate(pooled)
        d = np.sort(d[np.isfinite(d)])
        if d.size < 2:
            continue
        surv = 1.0 - np.arange(d.size) / d.size
        label = f"{mesh_heading(mesh)} measured ({d.size})"
        lines = ax.plot(d, np.log10(surv), lw=1.5, label=label)
        m, s = d.mean(), d.std(ddof=1)
        ax.plot(t, _log10_ndtr(-(t - m) / s), "--", lw=1, color=lines[0].get_color(),
                label=f"{mesh_heading(mesh)} N({m:.3f}, {s:.3f}²)")  # fmt: skip
    ax.set_ylim(-20, 0.2)
    ax.set_xlabel("threshold T on D_L")
    ax.set_ylabel("log10 Pfa(T)")
    ax.set_title("False-alarm probability against threshold (batch H0, all attacks)")
    ax.legend(fontsize=7)
    fig.savefig(path, dpi=110)
    return path


def write_plots(cells: dict[tuple[str, str], CellData], out_dir: Path) -> list[Path]:
    """All figures of a run into ``out_dir``; returns their paths.

    Raises ImportError without matplotlib."""
    import matplotlib  # noqa: F401  (raise ImportError early)

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    meshes = mesh_order(list(dict.fromkeys(m for m, _ in cells)))
    paths = []
    for mesh in meshes:
        paths.append(plot_roc(cells, mesh, out_dir / f"roc_{mesh}.png"))
        paths.append(plot_histograms(cells, mesh, out_dir / f"hist_{mesh}.png"))
    paths.append(plot_pfa_threshold(cells, meshes, out_dir / "pfa_threshold.png"))
    return paths
