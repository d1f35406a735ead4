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
"""
from __future__ import annotations

import dataclasses
import time
from collections import deque

import numpy as np

from stemsolver import ConfigError, Model, Scene, Simulation, SolverOptions
from stemsolver.geometry.curves import curve_distance
from stemsolver.problem.model import check_resolution
from stemsolver.regular.schemes import SCHEME_CLASSES


def richardson(difference: float, order: int) -> float:
    """The error of the finer of two runs at steps h and 2 h whose results differ by ``difference``."""
    return difference / (2.0 ** order - 1.0)


def estimate_order(effects: frozenset[str], scheme: str) -> int:
    """p: 1 with contact (the push-out's splitting error), else the scheme's design order."""
    return 1 if "contact" in effects else SCHEME_CLASSES[scheme].order


def companion_options(options: SolverOptions) -> SolverOptions:
    """The same options at 2 ds and 2 dt."""
    return dataclasses.replace(options, ds=2 * options.ds, dt=None if options.dt is None else 2 * options.dt,
                               error_estimate=False)


def error_estimate(scene: Scene, model: Model, options: SolverOptions, P: np.ndarray,
                   effects: frozenset[str]) -> dict:
    """Run the companion of a completed run whose final curve is ``P`` and estimate the run's error."""
    clock = time.perf_counter()
    order = estimate_order(effects, options.scheme)
    row = {"error_order": order, "error_curve": None, "error_tip": None}
    companion = companion_options(options)
    try:
        check_resolution(scene, model, companion)
        sim = Simulation(scene, model, companion)
        final = deque(sim.steps(), maxlen=1)[0]
        row["error_companion"] = sim.summary.status
    except ConfigError as error:
        final, row["error_companion"] = None, f"failed: {error}"
    if final is not None and row["error_companion"] == "completed":
        row["error_curve"] = richardson(curve_distance(final.P, P), order)
        row["error_tip"] = richardson(float(np.linalg.norm(final.P[-1] - P[-1])), order)
    row["seconds_companion"] = time.perf_counter() - clock
    return row
