"""Atomic table writes, aggregation of run directories, and the drift comparison."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from pipeline.tables import compare
from pipeline.tables.aggregate import aggregate
from pipeline.tables.io import read_table, write_json, write_table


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
    assert not result.failed and result.report().splitlines() == ["3 rows matched on overrides", "tables agree"]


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
    assert len(err) == 1 and "give --key" in err[0]
    assert compare.main([str(tmp_path / "ref.csv"), str(tmp_path / "nokey.csv"), "--key", "overrides"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no key column overrides" in err[0]


def test_summary_json_is_strict_json_with_null_for_undefined_and_infinite(tmp_path):
    import json

    write_json({"alpha": float("inf"), "pass_turn_0": float("nan"), "nested": [1.0, float("-inf")], "x": 1.5},
               tmp_path / "s.json")
    text = (tmp_path / "s.json").read_text()
    row = json.loads(text, parse_constant=lambda token: pytest.fail(f"{token} is not JSON"))
    assert row == {"alpha": None, "pass_turn_0": None, "nested": [1.0, None], "x": 1.5}


def test_aggregate_keeps_an_unreadable_summary_as_a_row(tmp_path):
    (tmp_path / "0").mkdir()
    write_json({"overrides": "x=0", "status": "completed", "x": 0}, tmp_path / "0" / "summary.json")
    for job, text in (("1", '{"overrides": "x=1", "sta'), ("2", "[1, 2]")):
        (tmp_path / job / ".hydra").mkdir(parents=True)
        (tmp_path / job / ".hydra" / "overrides.yaml").write_text(f"- x={job}\n")
        (tmp_path / job / "summary.json").write_text(text)
    (tmp_path / "runs.csv").write_text("stale\n")
    runs = aggregate(tmp_path, planned=["x=0", "x=1", "x=2", "x=3"])
    assert list(runs["status"]) == ["completed", "unreadable", "unreadable", "not_started"]
    assert list(runs["overrides"]) == ["x=0", "x=1", "x=2", "x=3"]
    assert "summary.json" in runs["message"].iloc[1] and "JSON list" in runs["message"].iloc[2]
    assert list(read_table(tmp_path / "runs.csv")["status"]) == list(runs["status"]), "the stale table is replaced"


def test_a_nan_key_is_reported_as_such(tmp_path, capsys):
    ref = table().assign(job=[0.0, 1.0, 2.0])
    new = ref.assign(job=[0.0, np.nan, 2.0])
    with pytest.raises(compare.KeyColumnError, match=r"new: key job is empty \(NaN or blank\) in 1 of 3 rows \(rows 1\)"):
        compare.compare(ref, new, ["job"])
    # an int key in one table and a float key in the other name the same rows
    assert not compare.compare(ref.assign(job=[0, 1, 2]), ref, ["job"]).failed


def test_the_aggregate_help_is_plain_text_naming_where_the_table_goes(capsys):
    from pipeline.tables import aggregate as command

    with pytest.raises(SystemExit) as done:
        command.main(["--help"])
    assert done.value.code == 0
    text = " ".join(capsys.readouterr().out.split())
    assert text.startswith("usage: python -m pipeline.tables.aggregate ")
    assert command.DESCRIPTION in text and "``" not in text and ":mod:" not in text
    assert "ROOT/runs.parquet and ROOT/runs.csv" in text
