"""solver.extrapolate: the run's final curve extrapolated with its companion at 2 ds, P + (P - P_2h) / (2^p - 1)."""
from __future__ import annotations

import dataclasses
from collections import deque

import numpy as np
import pandas as pd
import pytest

from pipeline.run.estimate import error_estimate
from pipeline.run.experiment import run_experiment
from pipeline.studies.accuracy import REFERENCE_DS, REFERENCE_M, REFERENCE_SCHEME, load_scene
from stemsolver import Simulation
from stemsolver.geometry.curves import curve_distance


def final_curve(scene, model, options) -> np.ndarray:
    return deque(Simulation(scene, model, options).steps(), maxlen=1)[0].P


def two_runs_combined(fine: np.ndarray, coarse: np.ndarray, order: int) -> np.ndarray:
    """The fine polygon plus (fine - coarse) / (2^p - 1), the coarse one interpolated at the fine
    nodes' arc lengths, each polygon's arc length summed from its own chords."""
    def arc(P):
        return np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(P, axis=0).T))))
    at = arc(fine)
    Q = np.column_stack([np.interp(at, arc(coarse), coarse[:, c]) for c in range(2)])
    return fine + (fine - Q) / (2 ** order - 1)


def test_extrapolating_a_first_order_run_gives_a_second_order_curve():
    """Free growth with ``rotation`` (order 1): the extrapolated curve's error against a converged
    ``midpoint`` reference is far below the run's and falls by about 4 per halving of ds."""
    scene, model, base = load_scene("free")
    ref = final_curve(scene, model, dataclasses.replace(base, ds=0.00125))
    plain, extrapolated = [], []
    for ds in (0.02, 0.01):
        options = dataclasses.replace(base, scheme="rotation", ds=ds)
        P = final_curve(scene, model, options)
        row, curve = error_estimate(scene, model, options, P, frozenset({"gravity"}))
        assert row["error_order"] == 1
        plain.append(curve_distance(P, ref))
        extrapolated.append(curve_distance(curve, ref))
    assert all(x < p / 20 for x, p in zip(extrapolated, plain)), (plain, extrapolated)
    assert 3.5 < extrapolated[0] / extrapolated[1] < 4.5, extrapolated


def test_the_run_writes_the_extrapolated_curve_and_its_tip(compose_experiment, tmp_path):
    """Simulation 2 at ds 0.05 with contact (p = 1): extrapolated.csv is 2 P - P_2h of the run and its
    companion, run here directly; the summary holds its tip and the estimate of the same two runs."""
    overrides = ["+experiment=two_obstacles", "solver.ds=0.05", "solver.T=5", "recording=off",
                 "solver.extrapolate=true"]
    row = run_experiment(compose_experiment(overrides, tmp_path), overrides)
    assert row["status"] == "completed" and row["error_companion"] == "completed" and row["error_order"] == 1
    table = pd.read_csv(tmp_path / "extrapolated.csv")
    assert list(table.columns) == ["s", "x", "y"]
    scene, model, options = load_scene("simulation2")
    fine = final_curve(scene, model, dataclasses.replace(options, ds=0.05))
    coarse = final_curve(scene, model, dataclasses.replace(options, ds=0.1))
    expected = two_runs_combined(fine, coarse, 1)
    np.testing.assert_allclose(table[["x", "y"]].to_numpy(), expected, rtol=0, atol=1e-12)
    assert (row["extrapolated_tip_x"], row["extrapolated_tip_y"]) == tuple(table[["x", "y"]].to_numpy()[-1])
    assert row["final_tip_x"] == pytest.approx(fine[-1, 0], abs=1e-12)


def test_a_companion_grid_the_scene_refuses_leaves_no_extrapolated_curve(compose_experiment, tmp_path):
    overrides = ["+experiment=two_obstacles", "solver.ds=0.08", "solver.T=3", "recording=off",
                 "solver.extrapolate=true"]
    row = run_experiment(compose_experiment(overrides, tmp_path), overrides)
    assert row["status"] == "completed" and row["error_companion"].startswith("failed: solver.ds")
    assert row["extrapolated_tip_x"] is None and not (tmp_path / "extrapolated.csv").exists()


@pytest.mark.slow
def test_extrapolated_rotation_reaches_1e_4_on_simulation2_where_the_run_does_not():
    """The accuracy study's Simulation 2 (T 5), ``rotation`` with dt = ds / 2 at ds 0.005: the run is
    2.9e-4 off the study's reference, its extrapolation below 1e-4 (docs/accuracy.md)."""
    scene, model, base = load_scene("simulation2")
    ref = final_curve(scene, model, dataclasses.replace(base, scheme=REFERENCE_SCHEME, ds=REFERENCE_DS,
                                                        dt=REFERENCE_DS / REFERENCE_M))
    options = dataclasses.replace(base, scheme="rotation", ds=0.005, dt=0.0025)
    P = final_curve(scene, model, options)
    _, curve = error_estimate(scene, model, options, P, frozenset({"gravity", "clinging", "contact"}))
    assert curve_distance(P, ref) > 2e-4
    assert curve_distance(curve, ref) < 1e-4
