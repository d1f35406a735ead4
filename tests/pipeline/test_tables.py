"""Atomic table writes, aggregation of run directories, and the drift comparison."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from pipeline import compare
from pipeline.aggregate import aggregate
from pipeline.tables import read_table, write_json, write_table


def table() -> pd.DataFrame:
    return pd.DataFrame({"overrides": ["a", "b", "c"], "status": ["completed", "breakdown", "failed"],
                         "steps": [10, 20, 3], "final_tip_y": [1.0, 2.5, np.nan], "clings_0": [True, False, None],
                         "max_E_after": [1e-7, 2e-7, np.nan], "seconds_total": [1.0, 2.0, 0.1]})


def test_a_failed_write_keeps_the_previous_table_and_no_temporary(tmp_path, monkeypatch):
    write_table(table(), tmp_path / "t")
    before = (tmp_path / "t.csv").read_bytes()

    def half_written(self, path, **kwargs):
        open(path, "w").write("overrides,sta")
        raise KeyboardInterrupt

    monkeypatch.setattr(pd.DataFrame, "to_csv", half_written)
    with pytest.raises(KeyboardInterrupt):
        write_table(table().assign(steps=0), tmp_path / "t")
    assert (tmp_path / "t.csv").read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.csv", "t.parquet"]


def test_csv_and_parquet_hold_the_same_table(tmp_path):
    write_table(table(), tmp_path / "t")
    assert not compare.compare(read_table(tmp_path / "t.csv"), read_table(tmp_path / "t.parquet"), ["overrides"]).failed


def test_aggregate_keeps_every_run_as_a_row(tmp_path):
    for job, status in (("10", "completed"), ("2", "interrupted")):
        (tmp_path / job).mkdir()
        write_json({"overrides": f"x={job}", "status": status, "x": int(job)}, tmp_path / job / "summary.json")
    (tmp_path / "3" / ".hydra").mkdir(parents=True)  # a job killed before its summary
    (tmp_path / "3" / ".hydra" / "overrides.yaml").write_text("- x=3\n")
    runs = aggregate(tmp_path)
    assert list(runs["run"]) == ["2", "3", "10"]
    assert list(runs["status"]) == ["interrupted", "missing", "completed"]
    assert list(runs["overrides"]) == ["x=2", "x=3", "x=10"]
    pd.testing.assert_frame_equal(read_table(tmp_path / "runs.parquet"), runs)


def test_equal_tables_agree_and_timings_are_not_compared():
    new = table().assign(seconds_total=[9.0, 9.0, 9.0]).iloc[::-1]
    result = compare.compare(table(), new, ["overrides"])
    assert not result.failed and result.report() == "tables agree"


def test_a_changed_label_or_count_is_drift():
    new = table()
    new.loc[0, "status"], new.loc[2, "steps"] = "failed", 4
    drift = compare.compare(table(), new, ["overrides"]).drift
    assert sorted(drift.index) == [("a", "status"), ("c", "steps")]


def test_missing_rows_and_columns_fail_new_ones_are_reported():
    result = compare.compare(table(), table().drop(index=1).drop(columns="steps").assign(extra=1), ["overrides"])
    assert result.failed
    assert result.missing_rows == ["b"] and result.missing_columns == ["steps"] and result.new_columns == ["extra"]
    report = result.report()
    assert "missing rows: b" in report and "missing columns: steps" in report


def test_the_command_exits_non_zero_on_drift_and_names_a_missing_key(tmp_path, capsys):
    write_table(table(), tmp_path / "ref")
    write_table(table().drop(columns="steps"), tmp_path / "new")
    assert compare.main([str(tmp_path / "ref.csv"), str(tmp_path / "ref.parquet")]) == 0
    assert compare.main([str(tmp_path / "ref.csv"), str(tmp_path / "new.csv")]) == 1
    assert "missing columns: steps" in capsys.readouterr().out
    write_table(table().drop(columns="overrides"), tmp_path / "nokey")
    assert compare.main([str(tmp_path / "ref.csv"), str(tmp_path / "nokey.csv")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no key column overrides" in err[0]

