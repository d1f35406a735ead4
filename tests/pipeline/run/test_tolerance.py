"""solver.tolerance in the app: the outputs are the finest level's, the summary and the levels table say
what the ladder did, a bad tolerance is a failed summary before the first step, a sweep tables the ladders."""
from __future__ import annotations

import dataclasses

import pandas as pd
import pytest

from pipeline.run.experiment import run_experiment
from pipeline.studies.accuracy import load_scene
from pipeline.tables.io import read_json, read_table
from stemsolver import run_ladder

FREE = ["+experiment=free_stem", "recording=off"]


@pytest.fixture(scope="module")
def ladder_run(compose_experiment, tmp_path_factory):
    out = tmp_path_factory.mktemp("ladder")
    overrides = [*FREE, "solver.tolerance=1e-3"]
    return run_experiment(compose_experiment(overrides, out), overrides), out


def test_the_outputs_are_those_of_the_finest_level(ladder_run):
    row, out = ladder_run
    levels = pd.read_csv(out / "levels.csv")
    metrics = pd.read_csv(out / "metrics.csv")
    assert row["status"] == "completed" and row["ladder_status"] == "resolved"
    assert len(levels) == row["levels"] >= 3 and (levels.ds.diff().dropna() < 0).all()
    assert levels.ds.iloc[-1] == row["ds_chosen"] and levels.dt.iloc[-1] == row["dt_chosen"]
    assert len(metrics) == levels.steps.iloc[-1] + 1, "one row per step of the finest level, and step 0"
    assert metrics.t.diff().dropna().max() == pytest.approx(row["dt_chosen"])


def test_the_summary_holds_the_tolerance_the_estimate_and_the_cost_of_each_level(ladder_run):
    row, out = ladder_run
    levels = pd.read_csv(out / "levels.csv")
    assert row["tolerance"] == 1e-3 and row["estimate_curve"] <= 1e-3
    assert row["estimate_curve"] == levels.estimate.iloc[-1] and row["observed_order"] == levels.order.iloc[-1]
    cpu = [row[f"cpu_s_level{j}"] for j in range(row["levels"])]
    assert cpu == pytest.approx(levels.cpu_s.tolist()) and row["cpu_s_ladder"] == pytest.approx(sum(cpu))


def test_the_app_runs_the_ladder_the_solver_runs(ladder_run):
    """The same levels and final curve as stemsolver.run_ladder, which knows nothing of the app."""
    row, out = ladder_run
    scene, model, options = load_scene("free")
    ladder = run_ladder(scene, model, dataclasses.replace(options, tolerance=1e-3))
    levels = pd.read_csv(out / "levels.csv")
    assert [lv.ds for lv in ladder.levels] == pytest.approx(levels.ds.tolist(), rel=1e-12)
    assert [lv.estimate for lv in ladder.levels[2:]] == pytest.approx(levels.estimate.iloc[2:].tolist(), rel=1e-9)
    assert ladder.final.P[-1].tolist() == pytest.approx([row["final_tip_x"], row["final_tip_y"]], rel=1e-12)


@pytest.mark.parametrize("value, start", [("0", "solver.tolerance: 0.0 must be a number > 0"),
                                          ("nan", "solver.tolerance: nan must be a number > 0"),
                                          ("1e-13", "solver.tolerance: 1e-13 needs ds = ")])
def test_a_bad_tolerance_fails_before_the_first_step_in_one_line(compose_experiment, tmp_path, value, start):
    overrides = [*FREE, f"solver.tolerance={value}"]
    row = run_experiment(compose_experiment(overrides, tmp_path), overrides)
    assert row["status"] == "failed" and row["steps"] == 0 and row["message"].startswith(start)
    assert "\n" not in row["message"]
    assert not (tmp_path / "metrics.csv").exists() and not (tmp_path / "levels.csv").exists()


def test_a_sweep_at_a_tolerance_runs_a_ladder_per_job_and_tables_its_columns(start_cli, tmp_path):
    """``-m model.gamma=3,7 solver.tolerance=3e-2``: each job's summary has the ladder's columns, and so has
    the sweep's table, one row per job."""
    sweep = tmp_path / "sweep"
    proc = start_cli("pipeline", "-m", "+experiment=two_obstacles", "model.gamma=3,7", "solver.T=3",
                     "solver.tolerance=3e-2", "recording=off", f"hydra.sweep.dir={sweep}", cwd=tmp_path)
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    columns = ["tolerance", "ladder_status", "ladder_reason", "ladder_scheme", "ds_chosen", "dt_chosen",
               "estimate_curve", "observed_order", "levels", "cpu_s_ladder"]
    jobs = [read_json(sweep / job / "summary.json") for job in ("0", "1")]
    assert all(set(columns) <= set(row) and row["tolerance"] == 3e-2 for row in jobs)
    assert all(row["ladder_status"] in ("resolved", "unresolved") and row["levels"] >= 3 for row in jobs)
    table = read_table(sweep / "runs.parquet")
    assert table["model.gamma"].tolist() == [3.0, 7.0]
    assert table[columns].to_dict("records") == [{k: row[k] for k in columns} for row in jobs]
