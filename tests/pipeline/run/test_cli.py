"""``python -m pipeline`` end to end, as a user runs it: files written, bad input, Ctrl-C, sweeps.

Each start of the command costs about a second, so the runs of a test module
are started together and awaited together.
"""
from __future__ import annotations

import subprocess

import numpy as np
import pandas as pd
import pytest

from pipeline.tables import aggregate
from pipeline.tables.io import read_json, read_table

COARSE = ("solver.ds=0.02",)
EXPERIMENTS = ("free_stem", "simulation1_left", "simulation1_right", "two_obstacles")


def wait(proc: subprocess.Popen, timeout: float = 300) -> tuple[int, str, str]:
    out, err = proc.communicate(timeout=timeout)
    return proc.returncode, out, err


@pytest.fixture(scope="module")
def runs(start_cli, tmp_path_factory):
    """Each base experiment run once through ``python -m pipeline`` into its own run dir."""
    root = tmp_path_factory.mktemp("runs")
    procs = {name: start_cli("pipeline", f"+experiment={name}", *COARSE, f"hydra.run.dir={root / name}", cwd=root)
             for name in EXPERIMENTS}
    return {name: (root / name, *wait(proc)) for name, proc in procs.items()}


@pytest.mark.parametrize("name", EXPERIMENTS)
def test_a_run_writes_its_files(runs, name):
    run, code, out, err = runs[name]
    assert code == 0, err
    for file in ("recording.rrd", "metrics.parquet", "metrics.csv", "summary.json", ".hydra/config.yaml",
                 ".hydra/overrides.yaml", "pipeline.log"):
        assert (run / file).is_file(), file
    assert not list(run.glob(".*.tmp")), "a temporary table was left behind"
    metrics, summary = read_table(run / "metrics.parquet"), read_json(run / "summary.json")
    pd.testing.assert_frame_equal(read_table(run / "metrics.csv"), metrics, check_exact=True)
    assert summary["experiment"] == name and summary["status"] == "completed"
    assert summary["overrides"] == f"+experiment={name} solver.ds=0.02" and summary["solver.ds"] == 0.02
    assert list(metrics["step"]) == list(range(summary["steps"] + 1))
    assert metrics["t"].iloc[-1] == pytest.approx(summary["solver.T"]) == summary["t_end"]
    last = metrics.iloc[-1]
    assert (summary["final_tip_x"], summary["final_tip_y"], summary["final_length"]) == \
        (last["tip_x"], last["tip_y"], last["length"])
    # the summary names the effects that ran and times each phase
    effects = set(summary["effects"].split(","))
    assert ("contact" in effects) == (name != "free_stem") and "gravity" in effects
    assert ("clinging" in effects) == (name == "two_obstacles")
    assert summary["seconds_total"] >= summary["seconds_setup"] + summary["seconds_regular"] + summary["seconds_pushout"]
    assert summary["seconds_setup"] > 0 and summary["seconds_regular"] + summary["seconds_pushout"] > 0
    if name == "free_stem":
        assert summary["distance_evaluations"] == 0 and summary["qp_solves"] == 0
        assert summary["max_mu_mass"] == 0 and "winding_0" not in summary


def test_the_summary_extremes_are_those_of_the_metrics_table(runs):
    from pipeline.tables.metrics import EXTREMES

    run = runs["two_obstacles"][0]
    metrics, summary = read_table(run / "metrics.parquet"), read_json(run / "summary.json")
    for column, (source, how) in EXTREMES.items():
        assert summary[column] == getattr(metrics[source], how)(), column
    assert summary["max_E_after"] < summary["max_E_before"]


def test_a_recording_is_readable(runs, verify_recording):
    verify_recording(runs["two_obstacles"][0] / "recording.rrd")


BAD_INPUT = {  # case: (overrides, the field the message must name, a domain check of pipeline.config.build?)
    "negative radius": (("+experiment=two_obstacles", "scene.obstacles.0.radius=-0.5"), "scene.obstacles[0].radius", True),
    "ds = 0": (("solver.ds=0",), "solver.ds", True),
    "ds < 0": (("solver.ds=-0.01",), "solver.ds", True),
    "stem inside an obstacle": (("+experiment=two_obstacles", "scene.obstacles.0.center=[0.0,0.35]",
                                 "scene.obstacles.0.radius=0.3"), "scene.obstacles[0]", True),
    "obstacle contains the root": (("+experiment=two_obstacles", "scene.obstacles.0.center=[0.0,0.2]"),
                                   "scene.obstacles[0]", True),
    "NaN value": (("model.beta=nan",), "model.beta", True),
    "unknown experiment": (("+experiment=no_such_study",), "experiment", False),
    "unknown key": (("model.stiffness=1",), "model.stiffness", False),
    "wrong type": (("solver.ds=fine",), "solver.ds", False),
}


@pytest.fixture(scope="module")
def bad_runs(start_cli, tmp_path_factory):
    root = tmp_path_factory.mktemp("bad")
    procs = {case: start_cli("pipeline", *args, f"hydra.run.dir={root / str(i)}", cwd=root)
             for i, (case, (args, _, _)) in enumerate(BAD_INPUT.items())}
    return {case: (root / str(i), *wait(proc)) for i, (case, proc) in enumerate(procs.items())}


@pytest.mark.parametrize("case", BAD_INPUT)
def test_bad_input_exits_with_one_line_naming_the_field(bad_runs, case):
    run, code, out, err = bad_runs[case]
    _, field, domain = BAD_INPUT[case]
    assert code != 0
    assert "Traceback" not in err
    first = err.strip().splitlines()[0]
    assert field in first, err
    if domain:  # the solver's own validation, before the run folder is made: one line, exit 2
        assert code == 2 and len(err.strip().splitlines()) == 1, err
        assert not run.exists()
    else:  # Hydra's own message, at composition: no run at all
        assert not (run / "summary.json").exists()
    if case == "unknown experiment":
        assert all(name in first for name in EXPERIMENTS)


def test_a_sweep_in_parallel_keeps_a_failed_job_as_a_row(start_cli, tmp_path):
    sweep = tmp_path / "sweep"
    code, out, err = wait(start_cli("pipeline", "-m", "hydra/launcher=joblib", "+experiment=free_stem",
                                    "solver.T=3,0.1", "solver.ds=0.05", "recording=off",
                                    f"hydra.sweep.dir={sweep}", cwd=tmp_path))
    assert code == 1, err  # a job failed: the sweep says so, after writing every job's row
    assert "1 of 2 runs did not finish (failed)" in err
    table = read_table(sweep / "runs.parquet")  # written by the callback at the end of the sweep
    assert list(table["run"]) == ["0", "1"]
    assert list(table["solver.T"]) == [3.0, 0.1]
    assert list(table["status"]) == ["completed", "failed"]
    assert "solver.T" in table["message"].iloc[1]
    assert table["steps"].iloc[0] == read_table(sweep / "0" / "metrics.parquet")["step"].iloc[-1]
    assert aggregate.main([str(sweep)]) == 0  # the command gives the same table
    pd.testing.assert_frame_equal(read_table(sweep / "runs.parquet"), table)


@pytest.mark.slow
def test_a_sweep_with_submitit_local(start_cli, tmp_path):
    sweep = tmp_path / "sweep"
    code, out, err = wait(start_cli("pipeline", "-m", "hydra/launcher=submitit_local", "+experiment=free_stem",
                                    "model.kappa=0.5,1", "solver.ds=0.05", "recording=off",
                                    f"hydra.sweep.dir={sweep}", cwd=tmp_path))
    assert code == 0, err
    table = read_table(sweep / "runs.csv")
    assert list(table["status"]) == ["completed", "completed"]
    assert list(table["model.kappa"]) == [0.5, 1.0]
    # a stronger response to gravity lifts the tilted stem more
    assert np.diff(table["final_tip_y"].to_numpy())[0] > 0


def test_the_collector_off_for_the_start_up_is_on_again_before_hydra_starts():
    """``python -m pipeline`` imports with the garbage collector off; it is on again, with the objects of the
    start-up out of its reach, before Hydra composes anything."""
    import gc

    from pipeline.__main__ import resume_collector

    gc.disable()
    try:
        resume_collector()
        assert gc.isenabled() and gc.get_freeze_count() > 0
    finally:
        gc.unfreeze()
        gc.enable()
