"""Static figures of a planar run for a paper, with matplotlib.

:func:`stem_figure` draws what the paper's Section 7 figures show: the stem
P(t, .) at chosen times over the obstacles, the last one bold, its contact set
chi(t) as points of area proportional to mu_k, and below it the measure mu_k
along arc length at that time (the point masses of (410)).  The obstacles are
drawn from their signed distance Phi (sdist), filled where Phi < 0, so every
shape is drawn the same way.  ``python -m pipeline.studies.figures`` (``make
figures``) draws the paper's cases into ``docs/figures/`` as PNG and PDF.
"""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from stemsolver import Scene
from stemsolver.run.solver import Run

STEM = "#2a7a2a"
CONTACT = "#c0392b"
OBSTACLE = "#8c8c8c"


def view_box(run: Run, scene: Scene, margin: float = 0.15) -> tuple[np.ndarray, np.ndarray]:
    """The box of every kept curve and of the bounded obstacles, widened by ``margin`` of its size."""
    points = np.concatenate([P for _, P in run.curves()])
    lo, hi = points.min(axis=0), points.max(axis=0)
    for obstacle in scene.obstacles:
        a, b = obstacle.bounds()
        if np.all(np.isfinite(a)) and np.all(np.isfinite(b)):
            lo, hi = np.minimum(lo, a), np.maximum(hi, b)
    pad = margin * max(hi - lo)
    return lo - pad, hi + pad


def chosen_records(run: Run, times: Sequence[float] | None, count: int = 6):
    """The kept records nearest to ``times`` (default: ``count`` evenly spread), in time order."""
    records = run.records
    if times is None:
        picks = np.linspace(0, len(records) - 1, min(count, len(records))).round().astype(int)
    else:
        t = np.array([r.t for r in records])
        picks = [int(np.argmin(abs(t - wanted))) for wanted in times]
    return [records[i] for i in sorted(set(picks))]


def stem_figure(run: Run, scene: Scene, times: Sequence[float] | None = None, title: str = "",
                path: Path | None = None, resolution: int = 400):
    """The figure of a planar run: the stem at ``times`` over the obstacles, chi(t) and mu_k at the last.

    Parameters
    ----------
    run : a :class:`stemsolver.run.solver.Run` (``simulate``); its kept records are drawn.
    scene : the run's scene (its obstacles).
    times : the times to draw (the nearest kept records); default six spread over the run.
    title : the figure's title.
    path : if given, the figure is saved as ``path.png`` and ``path.pdf``.
    resolution : grid points per side of the obstacles' signed distance.

    Returns the matplotlib Figure.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if scene.dim != 2:
        raise ValueError("stem_figure draws planar runs (scene.dim == 2)")
    records = chosen_records(run, times)
    lo, hi = view_box(run, scene)
    fig, (ax, below) = plt.subplots(2, 1, figsize=(5.0, 7.2), height_ratios=(3.2, 1.0))
    if scene.obstacles:
        x, y = np.meshgrid(np.linspace(lo[0], hi[0], resolution), np.linspace(lo[1], hi[1], resolution))
        grid = np.column_stack((x.ravel(), y.ravel()))
        phi = np.min([obstacle.sdist(grid)[0] for obstacle in scene.obstacles], axis=0).reshape(x.shape)
        ax.contourf(x, y, phi, levels=[-np.inf, 0.0], colors=[OBSTACLE], alpha=0.45)
        ax.contour(x, y, phi, levels=[0.0], colors=[OBSTACLE], linewidths=1.0)
    for i, record in enumerate(records):
        last = i == len(records) - 1
        ax.plot(*record.P.T, color=STEM, lw=2.2 if last else 0.9, alpha=1.0 if last else 0.35 + 0.5 * i / len(records),
                label=f"t = {record.t:.3g}" if last else None)
    final = records[-1]
    if len(final.chi):
        mu = np.asarray(final.mu, dtype=float)
        ax.scatter(*final.P[final.chi].T, s=6 + 90 * mu / mu.max(), color=CONTACT, zorder=3,
                   label=r"$\chi(t)$, area $\propto \mu$")
    ax.set(xlim=(lo[0], hi[0]), ylim=(lo[1], hi[1]), aspect="equal", xlabel="x", ylabel="y", title=title)
    ax.legend(loc="upper left", fontsize=8, frameon=False)
    s = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(final.P, axis=0), axis=1))))
    if len(final.chi):
        below.vlines(s[final.chi], 0.0, final.mu, color=CONTACT, lw=1.5)
    below.set(xlim=(0.0, s[-1]), xlabel="arc length s", ylabel=r"$\mu_k$ at $t = %.3g$" % final.t)
    below.axhline(0.0, color="black", lw=0.5)
    fig.tight_layout()
    if path is not None:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        for suffix in (".png", ".pdf"):
            fig.savefig(Path(path).with_suffix(suffix), dpi=150)
    return fig
