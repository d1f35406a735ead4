"""How the viewer lays a run out: the science first, the solver's diagnostics in a tab of their own.

The default blueprint (stored in the ``.rrd``) gives most of the window to the
stem view (the obstacles Omega, the grown part P(t, [0, t]), the contact set
chi(t) and a scale bar) with the measure mu_k of (410) along arc length below
it.  Beside them, a tab *energies and norms* plots, on the ``t`` timeline, the
quantities the paper bounds: the penetration depth E before and after the
push-out (Ego), (ol3), ||omega_k|| (57), (59), the mass of mu_k (mubo), the
energy (E33) and the tip: the plots of the metrics not declared a ``diagnostic``
(:mod:`stemsolver.run.metrics`).  A second tab holds the *description* (experiment,
parameters, status, outcome) and a third the *solver diagnostics* (wall times,
counts, nodes, |k| drift, length); only the first is open.  The time panel is
on ``t`` and follows the data, so a finished recording opens on its final state.
"""
from __future__ import annotations

import numpy as np
import rerun.blueprint as rrb

from ..tables.metrics import CONTACT_ONLY, METRICS, PLOT_ORDER, PLOTS

STEM_COLOR = (46, 160, 67)
#: Names of the tabs beside the stem view, in order.
TABS = ("energies and norms", "description", "solver diagnostics")
DESCRIPTION = "/description"
#: The plots of the model's quantities; the others (every series a ``diagnostic`` of the solver's work) are
#: the solver diagnostics.
SCIENCE = tuple(dict.fromkeys(metric.plot for metric in METRICS if not metric.diagnostic))


def plots(effects: tuple[str, ...], dim: int) -> list[str]:
    """The plots (``/series/<plot>``) a run with these effects fills, in the order of ``PLOT_ORDER``."""
    names = [name for name in PLOTS if "contact" in effects or name not in CONTACT_ONLY]
    if dim == 2:
        names.remove("tip_z")
    filled = set(PLOTS[name] for name in names)
    return sorted(filled, key=lambda plot: PLOT_ORDER.index(plot) if plot in PLOT_ORDER else len(PLOT_ORDER))


def scale_length(lo: np.ndarray, hi: np.ndarray) -> float:
    """A round length (1, 2 or 5 times a power of ten) about a fifth of the box's largest side."""
    size = max(float(np.max(np.asarray(hi) - np.asarray(lo))), 1e-9) / 5
    power = 10.0 ** np.floor(np.log10(size))
    return float(next(m * power for m in (5, 2, 1) if m * power <= size))


def padded(lo: float, hi: float) -> tuple[float, float]:
    """The range [lo, hi] with 5% room on both sides (a unit range around a constant)."""
    pad = 0.05 * (hi - lo) if hi > lo else max(abs(lo), 1.0)
    return lo - pad, hi + pad


def _framing(dim: int, bounds) -> dict:
    """The stem view's opening frame on the box ``bounds`` of the stem over the run (with its scale bar)."""
    if bounds is None:
        return {}
    lo, hi = bounds
    if dim == 2:
        pad = 0.05 * float(np.max(hi - lo))
        # the view's y axis points down: the y flip of /world maps y to -y; room below for the scale bar
        return {"visual_bounds": rrb.VisualBounds2D(x_range=(lo[0] - pad, hi[0] + pad),
                                                    y_range=(-hi[1] - pad, -lo[1] + 3 * pad))}
    centre, size = (lo + hi) / 2, max(float(np.max(hi - lo)), 1e-3)
    # look at the stem from the front, a little from the side and above, z up
    return {"eye_controls": rrb.EyeControls3D(position=centre + 1.8 * size * np.array([0.45, -0.8, 0.4]),
                                              look_target=centre, eye_up=(0.0, 0.0, 1.0))}


def blueprint(effects: tuple[str, ...], dim: int, bounds: tuple[np.ndarray, np.ndarray] | None = None,
              ranges: dict[str, tuple[float, float]] | None = None, *, bare: bool = False) -> rrb.Blueprint:
    """The default layout of a run's recording (see the module docstring).

    ``bare`` hides the viewer's top panel (its menu, and the warnings it shows
    about the graphics driver): for pictures.

    With ``bounds`` (the model-space box of the stem over the run) the stem view
    opens framed on it, and with ``ranges`` each plot opens on its data's range:
    :meth:`pipeline.recording.writer.StreamWriter.close` sends that blueprint once
    the run is known, so the viewer (and a screenshot) does not wait for its own fitting.
    """
    view = rrb.Spatial2DView if dim == 2 else rrb.Spatial3DView
    # The origin is the root, so that the static transform of /world (the y flip of a
    # planar scene) applies: a view ignores the transform of its own origin.
    left = [view(origin="/", contents="/world/**", name="stem, contact set chi(t)", **_framing(dim, bounds))]
    if "contact" in effects:
        left.append(rrb.BarChartView(origin="/mu", name="mu_k along arc length"))
    ranges = ranges or {}

    def series(plot: str) -> rrb.TimeSeriesView:
        axis = {"axis_y": rrb.ScalarAxis(range=padded(*ranges[plot]))} if plot in ranges else {}
        return rrb.TimeSeriesView(origin=f"/series/{plot}", name=plot, **axis)

    filled = plots(effects, dim)
    science = [series(plot) for plot in filled if plot in SCIENCE]
    diagnostics = [series(plot) for plot in filled if plot not in SCIENCE]
    tabs = rrb.Tabs(rrb.Vertical(*science, name=TABS[0]),
                    rrb.TextDocumentView(origin=DESCRIPTION, name=TABS[1]),
                    rrb.Grid(*diagnostics, grid_columns=2, name=TABS[2]), active_tab=0)
    return rrb.Blueprint(
        rrb.Horizontal(rrb.Vertical(*left, row_shares=[3, 1][:len(left)]), tabs, column_shares=[3, 2]),
        rrb.TimePanel(timeline="t", play_state="following", state="collapsed"),
        rrb.TopPanel(state="hidden" if bare else "expanded"), rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"))
