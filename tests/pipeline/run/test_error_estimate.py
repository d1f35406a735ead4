"""solver.error_estimate: the companion run at 2 ds and the Richardson estimate in the summary."""
from __future__ import annotations

import dataclasses
from collections import deque

import numpy as np
import pytest

from pipeline.run.experiment import run_experiment
from pipeline.run.estimate import error_estimate, estimate_order, richardson
from pipeline.studies.accuracy import curve_distance, load_scene
from stemsolver import Simulation


@pytest.mark.parametrize("order", [1, 2])
def test_richardson_gives_the_error_of_a_quantity_of_known_order(order):
    exact, C, h = 1.0, 0.7, 0.01
    u = lambda step: exact + C * step ** order
    assert richardson(abs(u(2 * h) - u(h)), order) == pytest.approx(abs(u(h) - exact), rel=1e-9)


def test_the_order_is_that_of_the_scheme_on_free_growth_and_one_with_contact():
    assert estimate_order(frozenset({"gravity"}), "midpoint") == 2
    assert estimate_order(frozenset({"gravity"}), "rotation") == 1
    assert estimate_order(frozenset({"gravity", "contact"}), "midpoint") == 1


def final_curve(scene, model, options):
    return deque(Simulation(scene, model, options).steps(), maxlen=1)[0].P


def test_the_estimate_of_a_second_order_run_tracks_its_error_against_a_fine_reference():
    scene, model, base = load_scene("free")
    ref = final_curve(scene, model, dataclasses.replace(base, ds=0.0025))
    ratios = []
    for ds in (0.05, 0.02):
        options = dataclasses.replace(base, ds=ds)
        P = final_curve(scene, model, options)
        estimate, _ = error_estimate(scene, model, options, P, frozenset({"gravity"}))
        ratios.append(estimate["error_curve"] / curve_distance(P, ref))
    assert all(0.5 < r < 2 for r in ratios), ratios
    assert ratios[0] == pytest.approx(ratios[1], rel=0.05), "the same constant at both ds: the order is right"


def test_the_summary_holds_the_estimate(compose_experiment, tmp_path):
    overrides = ["+experiment=two_obstacles", "model.gamma=7", "solver.ds=0.05", "recording=off",
                 "solver.error_estimate=true"]
    row = run_experiment(compose_experiment(overrides, tmp_path), overrides)
    assert row["status"] == "completed" and row["error_companion"] == "completed" and row["error_order"] == 1
    assert 0 < row["error_tip"] and 0 < row["error_curve"] < 1
    assert row["seconds_companion"] < row["seconds_total"]


def test_a_companion_grid_the_scene_refuses_leaves_the_run_and_says_why(compose_experiment, tmp_path):
    overrides = ["+experiment=two_obstacles", "solver.ds=0.08", "solver.T=3", "recording=off",
                 "solver.error_estimate=true"]
    row = run_experiment(compose_experiment(overrides, tmp_path), overrides)
    assert row["status"] == "completed"
    assert row["error_companion"].startswith("failed: solver.ds") and row["error_curve"] is None
    assert np.isfinite(row["winding_0"])


def test_without_the_option_no_companion_runs(compose_experiment, tmp_path):
    overrides = ["+experiment=free_stem", "solver.ds=0.05", "recording=off"]
    row = run_experiment(compose_experiment(overrides, tmp_path), overrides)
    assert not any(k.startswith("error_") or k == "seconds_companion" for k in row)
