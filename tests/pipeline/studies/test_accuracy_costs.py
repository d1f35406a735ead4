"""The costs the package ships for the ladder of resolutions are the committed accuracy study's."""
from __future__ import annotations

import io
from pathlib import Path

import pandas as pd

from pipeline.studies.accuracy import COSTS_COLUMNS, costs
from stemsolver.run.ladder import COSTS_FILE, Costs

STUDY = Path(__file__).resolve().parents[3] / "benchmarks" / "accuracy"


def test_the_shipped_costs_are_the_studys_runs():
    shipped = pd.read_csv(COSTS_FILE)
    study = pd.read_csv(io.StringIO(costs(pd.read_csv(STUDY / "accuracy.csv")).to_csv(index=False)))
    assert list(shipped.columns) == COSTS_COLUMNS
    pd.testing.assert_frame_equal(shipped, study, check_exact=True)


def test_the_reach_table_is_the_ladders_prediction_and_the_cheapest_run_of_the_study():
    reach = pd.read_csv(STUDY / "reach.csv")
    study = pd.read_csv(STUDY / "accuracy.csv")
    for row in reach.itertuples():
        met = study[(study.scene == row.scene) & (study.err_curve <= row.tolerance)]
        assert (row.cheapest_run_cpu_s == met.cpu_s.min()) if len(met) else pd.isna(row.cheapest_run_cpu_s)
    assert set(reach.scene) == set(Costs.load().scenes())
