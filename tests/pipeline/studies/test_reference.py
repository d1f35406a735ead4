"""The CI comparison: the fast suite against the committed reference table.

When a change of the results is intended, regenerate the table with
``python -m pipeline.studies.reference`` and commit it with the change.
"""
from __future__ import annotations

import pytest

from pipeline.tables import compare
from pipeline.studies.reference import REFERENCE, SUITE, run_suite
from pipeline.tables.io import read_table


@pytest.fixture(scope="module")
def suite(tmp_path_factory):
    return run_suite(tmp_path_factory.mktemp("suite"))


def test_the_suite_matches_the_reference(suite):
    result = compare.compare(read_table(REFERENCE), suite, ["overrides"])
    assert not result.failed, result.report()
    assert not result.new_rows, result.report()
    assert len(suite) == len(SUITE) and set(suite["status"]) == {"completed"}


def test_an_injected_drift_fails_the_comparison(suite):
    drifted = suite.copy()
    row = drifted.index[drifted["experiment"] == "two_obstacles"][0]
    drifted.loc[row, "final_tip_x"] += 1e-4
    result = compare.compare(suite, drifted, ["overrides"])
    assert result.failed
    assert [col for _, col in result.drift.index] == ["final_tip_x"]
