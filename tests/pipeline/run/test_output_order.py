"""The outputs of a run are renamed into place in the promised order: the metrics tables,
then ``summary.json`` last, so that a summary on disk means its tables are complete --
after a normal end and after a crash mid-run alike (docs/outputs.md)."""
from __future__ import annotations

import os

import pytest

from pipeline.run.experiment import run_experiment
from pipeline.tables.compare import ignored
from pipeline.tables.io import read_table
from stemsolver import Simulation

from tests.pipeline.run.crashes import crashing_after

OVERRIDES = ["+experiment=free_stem", "solver.ds=0.05", "solver.T=1.5", "recording=off"]


@pytest.fixture
def renames(monkeypatch):
    """The files renamed into place, in order, each with the metrics rows on disk at that moment."""
    done, rename = [], os.replace

    def spy(src, dst):
        rename(src, dst)
        out = os.path.dirname(dst)
        rows = {name: len(read_table(os.path.join(out, name))) for name in ("metrics.parquet", "metrics.csv")
                if os.path.exists(os.path.join(out, name))}
        done.append((os.path.basename(dst), rows))

    monkeypatch.setattr(os, "replace", spy)
    return done


def crash_after(monkeypatch, steps: int) -> None:
    """Make every simulation raise after ``steps`` steps, as a bug mid-run would."""
    monkeypatch.setattr(Simulation, "blocks", crashing_after(steps, RuntimeError("planted crash")))


@pytest.mark.parametrize("crash", [None, 4], ids=["completed", "crash-mid-run"])
def test_the_metrics_tables_are_in_place_before_the_summary(crash, renames, compose_experiment, tmp_path, monkeypatch):
    if crash is not None:
        crash_after(monkeypatch, crash)
    row = run_experiment(compose_experiment(OVERRIDES, tmp_path), OVERRIDES, progress=False)
    steps = row["steps"] + 1 if crash is None else crash  # records 0..steps, or those made before the crash
    assert row["status"] == ("completed" if crash is None else "failed")
    assert [name for name, _ in renames] == ["metrics.parquet", "metrics.csv", "summary.json"]
    assert renames[-1][1] == {"metrics.parquet": steps, "metrics.csv": steps}, "the summary before its tables"
    assert len(read_table(tmp_path / "metrics.csv")) == steps


def test_a_run_without_the_metrics_table_writes_only_its_summary_and_the_same_row(renames, compose_experiment,
                                                                                  tmp_path):
    """``metrics=False`` (a batch cell keeps only its summary): of the outputs only ``summary.json`` is
    written, the run folder is that of the run with its tables less the tables, and the summary row is that of the run with its tables but for the wall times."""
    row = run_experiment(compose_experiment(OVERRIDES, tmp_path / "with"), OVERRIDES, progress=False)
    renames.clear()
    bare = run_experiment(compose_experiment(OVERRIDES, tmp_path / "bare"), OVERRIDES, progress=False, metrics=False)
    assert [name for name, _ in renames] == ["summary.json"]
    files = {run: {p.name for p in (tmp_path / run).iterdir()} for run in ("with", "bare")}
    assert files["bare"] == files["with"] - {"metrics.parquet", "metrics.csv"} and "summary.json" in files["bare"]
    assert {k: v for k, v in bare.items() if not ignored(k)} == {k: v for k, v in row.items() if not ignored(k)}
