"""One experiment in-process (compose API + run_experiment): determinism and faults mid-run."""
from __future__ import annotations

import json

import pandas as pd
import pytest

import pipeline.run.experiment
from pipeline.run.experiment import run_experiment
from pipeline.tables.compare import ignored
from pipeline.tables.io import read_json, read_table
from stemsolver import Simulation

from tests.pipeline.run.crashes import crashing_after

COARSE = ["+experiment=two_obstacles", "solver.ds=0.02", "solver.T=3", "recording=off"]


def untimed(table: pd.DataFrame) -> pd.DataFrame:
    return table[[c for c in table.columns if not ignored(c)]]


def same_row(a: dict, b: dict) -> bool:
    """Equal summary rows, NaN equal to NaN (as JSON text)."""
    return json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)


def test_the_same_config_twice_gives_identical_tables(compose_experiment, tmp_path):
    rows = [run_experiment(compose_experiment(COARSE, tmp_path / run), COARSE) for run in "ab"]
    a, b = (read_table(tmp_path / run / "metrics.parquet") for run in "ab")
    assert a["contacts"].max() > 0, "the comparison must cover steps with contact"
    pd.testing.assert_frame_equal(untimed(a), untimed(b), check_exact=True)
    assert same_row(*({k: v for k, v in row.items() if not ignored(k)} for row in rows))


def test_the_default_config_runs_a_free_stem(compose_experiment, tmp_path, capsys):
    row = run_experiment(compose_experiment(["solver.ds=0.05", "recording=off"], tmp_path), [])
    assert row["status"] == "completed" and row["effects"] == "gravity" and row["experiment"] == "default"
    assert same_row(read_json(tmp_path / "summary.json"), row)
    assert capsys.readouterr().err == "", "no progress bar off a terminal"


def test_a_progress_bar_counts_every_step_when_asked(compose_experiment, tmp_path, capsys):
    row = run_experiment(compose_experiment(["solver.ds=0.05", "recording=off"], tmp_path), [], progress=True)
    bar = capsys.readouterr().err
    assert f"{row['steps'] + 1}/{row['steps'] + 1}" in bar


@pytest.mark.parametrize("tolerance", [None, 3e-2], ids=["one run", "a ladder"])
def test_every_run_loads_its_kernels_before_its_first_step(compose_experiment, tmp_path, monkeypatch, tolerance):
    """Each run, and each level of a ladder, calls ``Simulation.prepare`` before it steps, so that the first
    step's clocks (``seconds_regular``, ``seconds_pushout``, a level's CPU) do not count the kernels' loading."""
    calls = []
    prepare, blocks = Simulation.prepare, Simulation.blocks

    def prepared(self):
        calls.append(("prepare", id(self), self.steps_made))
        prepare(self)

    def stepped(self, *args):
        calls.append(("steps", id(self), self.steps_made))
        yield from blocks(self, *args)

    monkeypatch.setattr(Simulation, "prepare", prepared)
    monkeypatch.setattr(Simulation, "blocks", stepped)
    overrides = COARSE + ([f"solver.tolerance={tolerance}", "solver.scheme=auto"] if tolerance else [])
    row = run_experiment(compose_experiment(overrides, tmp_path), overrides)
    assert row["status"] in ("completed", "unresolved")
    runs = [sim for kind, sim, _ in calls if kind == "steps"]
    assert len(runs) == (1 if tolerance is None else row["levels"])
    assert calls == [call for sim in runs for call in (("prepare", sim, 0), ("steps", sim, 0))]


@pytest.fixture
def crash_after(monkeypatch):
    """Make the solver raise after ``n`` steps (0 to n - 1 streamed)."""
    def arm(n: int) -> None:
        monkeypatch.setattr(pipeline.run.experiment.Simulation, "blocks", crashing_after(n, FloatingPointError("injected fault")))

    return arm


def test_a_crash_mid_run_writes_the_partial_tables_and_a_failed_summary(compose_experiment, crash_after,
                                                                        verify_recording, tmp_path):
    crash_after(7)
    overrides = ["+experiment=two_obstacles", "solver.ds=0.05"]
    row = run_experiment(compose_experiment(overrides, tmp_path), overrides)
    assert row["status"] == "failed"
    assert row["message"].startswith("FloatingPointError: injected fault after step 6")
    assert row["steps"] == 6
    metrics = read_table(tmp_path / "metrics.csv")
    assert list(metrics["step"]) == list(range(7))
    assert row["final_tip_y"] == metrics["tip_y"].iloc[-1]
    assert row["effects"] == "clinging,contact,gravity" and row["seconds_pushout"] > 0
    assert same_row(read_json(tmp_path / "summary.json"), row)
    verify_recording(tmp_path / "recording.rrd")
