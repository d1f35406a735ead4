"""Every result column of the reference suite is compared, with tolerances pinned here.

The tolerances of :data:`pipeline.tables.compare.TOLERANCES` are written out below a second
time: loosening one, or ignoring a family of columns, must be a visible change of this
file too.  Against ``tests/reference/suite.csv`` itself: drift of 10 times its
tolerance in any single column fails the comparison, naming that column and row, and
drift of half of it passes.
"""
from __future__ import annotations

from fnmatch import fnmatchcase

import numpy as np
import pandas as pd
import pytest

from pipeline.tables import compare
from pipeline.studies.reference import REFERENCE
from pipeline.tables.io import read_table
from stemsolver import Model, Scene, SolverOptions, StraightStem, simulate

KEY = ["overrides"]
PINNED_IGNORED = ("seconds_*", "run", "version")
PINNED = {  # column or pattern: (rtol, atol), first match wins; declared in pipeline.tables.metrics
    "E_before": (1e-4, 1e-12), "max_E_before": (1e-4, 1e-12),
    "E_after": (1e-4, 1e-12), "max_E_after": (1e-4, 1e-12),
    "omega_L2": (1e-5, 1e-12), "max_omega_L2": (1e-5, 1e-12),
    "omega_Linf": (1e-5, 1e-12), "max_omega_Linf": (1e-5, 1e-12),
    "mu_mass": (1e-5, 1e-12), "total_mu_mass": (1e-5, 1e-12), "max_mu_mass": (1e-5, 1e-12),
    "energy": (1e-5, 1e-14),
    "k_drift": (0.0, 1e-12), "max_k_drift": (0.0, 1e-12),
    "*": (1e-7, 1e-10),
}
SUITE = read_table(REFERENCE)


def pinned(column: str) -> tuple[float, float]:
    return next(tol for pattern, tol in PINNED.items() if fnmatchcase(column, pattern))


def metrics_columns() -> list[str]:
    """The columns of a per-step metrics table (``metrics.parquet``), also compared with ``--key step``."""
    run = simulate(Scene(StraightStem(0.1, (0.0, 1.0))), Model(), SolverOptions(ds=0.05, T=0.2))
    return list(run.records[-1].scalars())


def result_columns() -> list[str]:
    return [c for c in SUITE.columns if c not in KEY and not any(fnmatchcase(c, p) for p in PINNED_IGNORED)]


def is_number(series: pd.Series) -> bool:
    return pd.api.types.is_numeric_dtype(series) and not pd.api.types.is_bool_dtype(series)


def test_the_tolerances_and_the_ignored_columns_are_the_pinned_ones():
    assert compare.TOLERANCES == PINNED and list(compare.TOLERANCES) == list(PINNED)
    assert tuple(compare.IGNORED) == PINNED_IGNORED
    for column in SUITE.columns:
        assert compare.ignored(column) == any(fnmatchcase(column, p) for p in PINNED_IGNORED)


def test_every_tolerance_pattern_is_the_first_match_of_a_result_or_metrics_column():
    """No pattern is dead: each is the one that decides some column of the suite or of a metrics table."""
    columns = result_columns() + metrics_columns()
    deciding = {next(p for p in PINNED if fnmatchcase(c, p)) for c in columns}
    assert deciding == set(PINNED)


def drift(table: pd.DataFrame, column: str, factor: float) -> str:
    """Move one value of ``column`` by ``factor`` times its pinned tolerance (a label: changed); its row key."""
    values = table[column]
    present = np.flatnonzero(values.notna().to_numpy())
    row = int(present[-1]) if present.size else 0
    value = values.iloc[row]
    if is_number(values):
        rtol, atol = pinned(column)
        table[column] = values.astype(float)
        value = float(value)
        table.loc[row, column] = value + factor * (atol + rtol * abs(value)) if np.isfinite(value) else 1.0
    else:
        table[column] = values.astype(object)
        table.loc[row, column] = (not value) if isinstance(value, (bool, np.bool_)) else f"{value}-changed"
    return table.loc[row, "overrides"]


def test_ten_tolerances_of_drift_in_each_result_column_fails_and_names_it():
    """Each result column drifted by 10 tolerances (one value each): every one is reported, once.
    The columns are compared independently, so each alone fails the comparison."""
    new = SUITE.copy()
    moved = {(drift(new, c, 10.0), c) for c in result_columns()}
    result = compare.compare(SUITE, new, KEY)
    assert result.failed and sorted(result.drift.index) == sorted(moved)


def test_half_a_tolerance_of_drift_in_every_numeric_column_passes():
    new = SUITE.copy()
    for column in result_columns():
        if is_number(SUITE[column]) and np.isfinite(SUITE[column].astype(float)).any():
            drift(new, column, 0.5)
    assert not compare.compare(SUITE, new, KEY).failed


@pytest.mark.parametrize("column", ["max_E_after", "max_omega_L2", "total_mu_mass", "max_k_drift", "winding_0",
                                    "steps", "status", "clings_0"])
def test_drift_in_a_single_column_fails(column):
    new = SUITE.copy()
    key = drift(new, column, 10.0)
    assert list(compare.compare(SUITE, new, KEY).drift.index) == [(key, column)]


def test_the_suite_compares_every_column_but_the_ignored_ones():
    assert len(result_columns()) == len(SUITE.columns) - len(KEY) - sum(
        any(fnmatchcase(c, p) for p in PINNED_IGNORED) for c in SUITE.columns)
    assert sum(is_number(SUITE[c]) for c in result_columns()) >= 40, "the suite's numeric results"
    ignored = SUITE.assign(**{c: "x" for c in SUITE.columns if compare.ignored(c)})
    assert not compare.compare(SUITE, ignored, KEY).failed
