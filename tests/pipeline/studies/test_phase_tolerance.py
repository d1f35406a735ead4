"""A phase map at a tolerance: every cell its own ladder of resolutions (``--tolerance``), the map's table
with each cell's chosen ds and ladder status, an unresolved ladder an unresolved cell, the plan's estimate
from the ladder's prediction."""
from __future__ import annotations

import math
from pathlib import Path

import pandas as pd
import pytest

from pipeline.config.build import build
from pipeline.studies.batch import cell_ids, compose_base, run_cells, verified
from pipeline.studies.phase import (JOB_SECONDS, MAPS, Plan, Resolution, main, map_table, resolution_table,
                                    unresolved, with_axes)
from pipeline.tables.io import read_json, read_table
from stemsolver.run.ladder import FIRST_LEVELS, Ladder

TOL = 3e-2
#: A 3 x 3 map of Simulation 2 to t = 3 at a loose tolerance; gamma 4, 5, 7 (4 moved onto the paper's value),
#: the paper's line delta0 = 0.05 its first row, with one window edge (neither -> curls_0) in gamma.
TINY = ["--map", "gamma_delta0", "--axis", "model.gamma=3:7:3", "--axis", "model.delta0=0.05:0.1:3",
        "--launcher", "basic", "solver.T=3"]
LADDER_COLUMNS = ("ladder_status", "ds_chosen", "dt_chosen", "estimate_curve", "observed_order", "cpu_s_ladder")


def test_a_map_at_a_tolerance_runs_a_ladder_per_cell_and_tables_its_resolution(tmp_path):
    """The tiny map with ``--tolerance`` and an edge width of 1 (one bisection run per edge): each cell's
    summary is a ladder's, with the scheme ``auto`` chose; the map has one resolution, named by the
    tolerance, and its table gives each cell's chosen ds and dt, estimate, observed order, ladder CPU seconds
    and status (unresolved: the ladder's); the window edge is bisected at the tolerance too."""
    out = tmp_path / "out"
    assert main([*TINY, "--tolerance", f"{TOL}", "--edge-width", "1", "--out", str(out)]) == 0
    summaries = {p.stem: read_json(p) for p in (out / "cells").glob("*.json")}
    assert len(summaries) == 9 + 1, "the nine cells and the one bisection run"
    scene, model, options = build(compose_base(["+experiment=two_obstacles", "solver.T=3", f"solver.tolerance={TOL}",
                                                "solver.scheme=auto"]))
    auto = Ladder(scene, model, options)
    for row in summaries.values():
        assert row["tolerance"] == TOL and row["solver.error_estimate"] is False
        assert row["ladder_status"] in ("resolved", "unresolved") and row["levels"] >= 3
        assert (row["ladder_scheme"], row["ladder_dt_ratio"]) == (auto.scheme, auto.dt_ratio)
        assert row["ds_chosen"] <= auto.ds[FIRST_LEVELS - 1] and row["cpu_s_ladder"] > 0
    assert sorted(p.name for p in out.glob("gamma_delta0*.csv")) == ["gamma_delta0.csv", "gamma_delta0_tol0_03.csv"]

    table = read_table(out / "gamma_delta0.parquet")
    assert len(table) == 9 and table[list(LADDER_COLUMNS)].notna().all().all()
    assert (table.outcome == table["outcome_tol0.03"]).all() and not table.changed.any()
    assert (table.unresolved == (table.ladder_status == "unresolved")).all()
    at = Resolution(TOL, "tolerance")
    plan = Plan(with_axes(MAPS["gamma_delta0"], TINY[3:6:2]), (at,), None, out / "cells", ("solver.T=3",))
    ids = cell_ids(plan.overrides(at), table[["model.gamma", "model.delta0"]].to_dict("records"))
    assert [tuple(summaries[i][k] for k in LADDER_COLUMNS) for i in ids] == \
           list(table[list(LADDER_COLUMNS)].itertuples(index=False, name=None))
    cost = pd.read_csv(out / "cost.csv")
    assert cost.tolerance.tolist() == [TOL] and cost.cells.tolist() == [9] and "ds" not in cost
    assert "the cells' ladders chose ds" in (out / "phase.md").read_text()

    [edge] = pd.read_csv(out / "windows.csv").itertuples()
    assert (edge.tolerance, edge.below, edge.above) == (TOL, "neither", "curls_0")
    assert (edge.lo, edge.hi) == (5.0, 6.0), "the bracket 5 ... 7 halved once, to the width 1"


def test_a_cell_whose_ladder_is_unresolved_is_unresolved_with_the_outcome_of_its_finest_level():
    """Summaries of a 2 x 2 map at a tolerance where every cell curls around the small disc, one of them a
    ladder that stopped ``unresolved`` with its finest level completed (the run's status is then
    ``unresolved``): it keeps that level's outcome; the cell, and only it, is unresolved."""
    phase_map = with_axes(MAPS["gamma_delta0"], ["model.gamma=6:7:2", "model.delta0=0.05:0.1:2"])
    values = phase_map.cells()
    rows = pd.DataFrame({"status": "completed", "curls_0": True, "curls_1": False, "tip_distance_0": 0.01,
                         "tip_distance_1": 2.0, "ladder_status": "resolved", "ds_chosen": 0.01, "cpu_seconds": 0.1},
                        index=range(4))
    rows.loc[2, ["status", "ladder_status"]] = "unresolved"
    table = map_table(phase_map, rows, values)
    final = resolution_table(phase_map, {Resolution(TOL, "tolerance"): table}, [False] * 4)
    assert final.outcome.tolist() == ["curls_0"] * 4
    assert final.unresolved.tolist() == [False, False, True, False]


def test_unresolved_at_fixed_resolutions_is_a_changed_outcome_or_a_tip_error_above_the_margin():
    table = pd.DataFrame({"changed": [True, False, False, False], "error_tip": [0.0, 0.3, 0.1, math.nan],
                          "decision_margin": [1.0, 0.2, 0.2, 0.2]})
    assert unresolved(table).tolist() == [True, True, False, False]


def test_a_real_unresolved_ladder_is_a_final_entry_of_the_store(tmp_path):
    """Simulation 2 at gamma 6 on the paper's line winds about the small disc without holding on, its final
    tip sensitive: at 3e-2 the ladder's estimate stays above the tolerance after its five levels.  Its entry
    is final (not run again), and the map reads it as an unresolved ``neither``."""
    phase_map = MAPS["gamma_delta0"]
    overrides = Plan(phase_map, (Resolution(TOL, "tolerance"),), None, tmp_path).overrides(Resolution(TOL, "tolerance"))
    values = [{"model.gamma": 6.0, "model.delta0": 0.05}]
    cells = [{"id": i, "values": v} for i, v in zip(cell_ids(overrides, values), values)]
    assert run_cells(overrides, cells, tmp_path) == 1
    entry = tmp_path / f"{cells[0]['id']}.json"
    row = read_json(entry)
    assert (row["status"], row["ladder_status"], row["levels"]) == ("unresolved", "unresolved", 5), row["message"]
    assert verified(entry) and run_cells(overrides, cells, tmp_path) == 0
    table = map_table(phase_map, pd.DataFrame([row]), values)
    assert table.outcome.tolist() == ["neither"] and table.ladder_status.tolist() == ["unresolved"]


def test_the_plan_at_a_tolerance_is_estimated_from_the_ladders_prediction():
    """Per cell the CPU seconds of the ladder's planned levels, at most those of its longest ladder (the
    levels it may add), plus the jobs' start-up; the scheme is ``auto`` unless an override names it."""
    phase_map = with_axes(MAPS["gamma_delta0"], ["model.gamma=3:7:3", "model.delta0=0.05:0.1:3"])
    at = Resolution(TOL, "tolerance")
    plan = Plan(phase_map, (at,), None, Path("unused"), ("solver.T=3",))
    plan.check()
    scene, model, options = build(compose_base(plan.overrides(at)))
    prediction = Ladder(scene, model, options).prediction
    assert options.scheme == "auto" and prediction.cpu_s < prediction.cpu_s_longest
    assert plan.cpu_estimate(lambda cells: 1, width=0) == pytest.approx(
        (9 * prediction.cpu_s + JOB_SECONDS, 9 * prediction.cpu_s_longest + JOB_SECONDS))
    named = Plan(phase_map, (at,), None, Path("unused"), ("solver.scheme=midpoint",))
    assert "solver.scheme=auto" not in named.overrides(at) and not named.estimated(at)
