"""The Richardson estimate of a run's error, from a companion run at twice its ds (``solver.error_estimate``).

A quantity u computed with steps h has, to leading order, the error C h^p; the
same run with steps 2 h has C (2 h)^p, so

    u_h - u_ref ~ (u_2h - u_h) / (2^p - 1),

and the distance between the two runs, divided by 2^p - 1, estimates the error
of the finer one.  The companion doubles ds and dt (dt = ds stays dt = ds).
The order p is the scheme's design order in dt (``Scheme.order``) on free
growth, and 1 with obstacles: the push-out (pig) is a projection, and
splitting it off the regular step (41) is first order in dt whatever the
regular step (docs/accuracy.md).  Two quantities at the final
time: the curve, max over arc length of |P_h - P_2h| at equal arc length
(:func:`stemsolver.geometry.curves.curve_distance`), and the tip.

Columns of the summary: ``error_order`` (p), ``error_curve``, ``error_tip``
(None when the companion did not complete), ``error_companion`` (its status, or
``failed: <reason>`` when its grid is refused) and ``seconds_companion``.

The same two runs extrapolate (``solver.extrapolate``): the run's final curve plus
its estimated error, P + (P - P_2h) / (2^p - 1), both polygons at the arc lengths
of the run's nodes, which removes the leading term C h^p.  With contact (p = 1)
the extrapolated curve 2 P_h - P_2h of ``rotation`` with dt = ds / 2 reaches a
curve error of 1e-4 on the accuracy study's Simulation 2 for less CPU time than
any plain run (docs/accuracy.md, *Richardson extrapolation of whole runs*).
"""
from __future__ import annotations

import dataclasses
import time
from collections import deque
from pathlib import Path

import numpy as np
import pandas as pd

from stemsolver import ConfigError, Model, Scene, Simulation, SolverOptions
from stemsolver.geometry.curves import arc_length, curve_distance
from stemsolver.problem.model import check_resolution
from stemsolver.run.ladder import richardson
from stemsolver.regular.schemes import SCHEME_CLASSES

from ..tables.io import write_table


def estimate_order(effects: frozenset[str], scheme: str) -> int:
    """p: 1 with contact (the push-out's splitting error), else the scheme's design order."""
    return 1 if "contact" in effects else SCHEME_CLASSES[scheme].order


def companion_options(options: SolverOptions) -> SolverOptions:
    """The same options at 2 ds and 2 dt."""
    return dataclasses.replace(options, ds=2 * options.ds, dt=None if options.dt is None else 2 * options.dt,
                               error_estimate=False, extrapolate=False)


def extrapolated(P: np.ndarray, coarse: np.ndarray, order: int) -> np.ndarray:
    """P + (P - P_2h) / (2^p - 1) at the arc lengths of P's nodes, the companion's final curve
    ``coarse`` (P_2h) taken along its own arc length."""
    s, at = arc_length(coarse), arc_length(P)
    Q = np.column_stack([np.interp(at, s, coarse[:, c]) for c in range(coarse.shape[1])])
    return P + (P - Q) / (2.0 ** order - 1.0)


def error_estimate(scene: Scene, model: Model, options: SolverOptions, P: np.ndarray,
                   effects: frozenset[str]) -> tuple[dict, np.ndarray | None]:
    """Run the companion of a completed run whose final curve is ``P`` and estimate the run's error.

    Returns the summary's columns and the extrapolated final curve (:func:`extrapolated`; None
    when the companion did not complete)."""
    clock = time.perf_counter()
    order = estimate_order(effects, options.scheme)
    row = {"error_order": order, "error_curve": None, "error_tip": None}
    companion = companion_options(options)
    try:
        check_resolution(scene, model, companion)
        sim = Simulation(scene, model, companion)
        final = deque(sim.blocks(), maxlen=1)[0].record(-1)
        row["error_companion"] = sim.summary.status
    except ConfigError as error:
        final, row["error_companion"] = None, f"failed: {error}"
    curve = None
    if final is not None and row["error_companion"] == "completed":
        row["error_curve"] = richardson(curve_distance(final.P, P), order)
        row["error_tip"] = richardson(float(np.linalg.norm(final.P[-1] - P[-1])), order)
        curve = extrapolated(P, final.P, order)
    row["seconds_companion"] = time.perf_counter() - clock
    return row, curve


def write_extrapolated(curve: np.ndarray | None, dim: int, out: Path) -> dict:
    """``extrapolated.csv`` in the run folder (the arc length s of each node and its ``dim``
    coordinates) and the summary's ``extrapolated_tip_x``, ``_y`` (``_z``); None without a
    completed companion."""
    axes = "xyz"[:dim]
    if curve is None:
        return {f"extrapolated_tip_{c}": None for c in axes}
    table = pd.DataFrame(curve, columns=list(axes))
    table.insert(0, "s", arc_length(curve))
    write_table(table, out / "extrapolated", formats=(".csv",))
    return {f"extrapolated_tip_{c}": float(v) for c, v in zip(axes, curve[-1])}
