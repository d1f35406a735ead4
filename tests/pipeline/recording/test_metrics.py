"""Every column of the metrics table is declared once in ``pipeline.tables.metrics``, and the rest derives from it."""
from __future__ import annotations

import pandas as pd
import pytest

from pipeline.tables import compare
from pipeline.tables import metrics
from pipeline.recording import replay
from pipeline.recording import writer
from stemsolver import Clinging, Disc, Model, Scene, SolverOptions, StraightStem, simulate
from stemsolver.run.metrics import REDUCTION_PREFIX


@pytest.fixture(scope="module")
def spatial_run():
    scene = Scene(StraightStem(0.1, (0.0, 0.0, 1.0)), (Disc((0.0, 0.1, 0.5), 0.3),))
    return simulate(scene, Model(beta=2.0, kappa=1.0, clinging=Clinging(4.0, 0.05)), SolverOptions(ds=0.05, T=1.0))


def test_every_column_of_the_metrics_table_is_declared(contact_run, free_run, spatial_run):
    for run in (contact_run, free_run, spatial_run):
        columns = pd.DataFrame([r.scalars() for r in run.records]).columns
        assert metrics.undeclared(columns) == []
    assert "contact" in spatial_run.summary.effects and "tip_z" in spatial_run.records[-1].scalars()


def test_an_undeclared_column_is_found():
    assert metrics.undeclared(["step", "t", "E_before", "curvature"]) == ["curvature"]


def test_the_tables_of_the_pipeline_are_the_declarations():
    assert writer.PLOTS is metrics.PLOTS and replay.INTEGER_COLUMNS is metrics.INTEGER_COLUMNS
    assert compare.TOLERANCES is metrics.TOLERANCES
    assert set(metrics.INTEGER_COLUMNS) == {"nodes", "pushout_iterations", "contacts"}
    assert metrics.EXTREMES["total_mu_mass"] == ("mu_mass", "sum")
    assert metrics.EXTREMES["max_E_after"] == ("E_after", "max")
    for column, (name, _) in metrics.EXTREMES.items():  # a summary column compares like its metric
        assert compare.tolerance(column) == compare.tolerance(name) == metrics.BY_NAME[name].tolerance
    assert compare.tolerance("final_tip_x") == metrics.DEFAULT_TOLERANCE


def test_each_declaration_is_complete():
    names = [metric.name for metric in metrics.METRICS]
    assert len(names) == len(set(names)) and not set(names) & set(metrics.INDEX)
    for metric in metrics.METRICS:
        assert metric.meaning and metric.unit and metric.plot
        assert set(metric.reductions) <= set(REDUCTION_PREFIX)
        rtol, atol = metric.tolerance
        assert rtol >= 0 and atol >= 0
