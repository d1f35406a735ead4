"""What ``python -m pipeline.tables.compare`` reports: which rows and columns, what moved and by how much.

docs/sweeps-and-tables.md: it "compares two tables row by row with the
per-column tolerances of TOLERANCES, prints what moved and by how much, and exits
non-zero on drift, a missing row or a missing column (and 2, with one line, on a
NaN in a key column)".  The numbers of the drift table are checked against
their definitions (change = new - reference, relative = change / |reference|),
the text against the lists it names.
"""
from __future__ import annotations

import re
import warnings

import numpy as np
import pandas as pd
import pytest

from pipeline.tables import compare
from pipeline.tables.io import write_table


def reference() -> pd.DataFrame:
    return pd.DataFrame({"overrides": ["a", "b", "c", "d"], "job": [0, 1, 2, 3],
                         "final_tip_x": [1.2345678912, -0.5, 0.0, np.inf],
                         "E_after": [1e-7, 2e-7, 3e-7, 4e-7],
                         "clings_0": [True, False, True, False], "status": ["completed"] * 3 + [None]})


def moved(report: str) -> int:
    """The count of moved values the report states."""
    [count] = re.findall(r"^(\d+) values moved beyond their tolerance:$", report, flags=re.MULTILINE)
    return int(count)


def listed(report: str, prefix: str) -> list[str]:
    """The comma-separated items of the report line that starts with ``prefix``."""
    [line] = [line for line in report.splitlines() if line.startswith(prefix)]
    return line[len(prefix):].split(", ")


def test_the_drift_table_gives_reference_new_change_relative_and_the_tolerance():
    ref = reference()
    new = ref.assign(final_tip_x=[1.2345688912, -0.5, 3e-9, 1.0], E_after=[1e-7, 2.5e-7, 3e-7, 4e-7],
                     clings_0=[True, True, True, False])
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a zero or infinite reference value is no reason for a warning
        drift = compare.compare(ref, new, ["overrides"]).drift
    assert list(drift.columns) == ["reference", "new", "change", "relative", "tolerance"]
    assert sorted(drift.index) == [("a", "final_tip_x"), ("b", "E_after"), ("b", "clings_0"),
                                   ("c", "final_tip_x"), ("d", "final_tip_x")]
    for (row, column), moved in drift.iterrows():
        i = "abcd".index(row)
        a, b = ref.loc[i, column], new.loc[i, column]
        if column == "clings_0":  # a flag is a label: equal or not, no tolerance
            assert (moved["reference"], moved["new"], moved["change"], moved["tolerance"]) == \
                   ("False", "True", "differs", "equal") and np.isnan(moved["relative"])
            continue
        assert (moved["reference"], moved["new"]) == (a, b)
        assert moved["change"] == b - a
        with np.errstate(divide="ignore", invalid="ignore"):
            assert moved["relative"] == pytest.approx(np.float64(b - a) / abs(a), nan_ok=True)
        rtol, atol = map(float, re.fullmatch(r"rtol (\S+), atol (\S+)", moved["tolerance"]).groups())
        assert (rtol, atol) == compare.tolerance(column)
    assert drift.loc[("a", "final_tip_x"), "relative"] == pytest.approx(1e-6 / 1.2345678912, rel=1e-6)
    assert drift.loc[("c", "final_tip_x"), "relative"] == np.inf


def test_a_missing_text_value_equals_an_empty_one_and_a_changed_one_is_drift():
    ref = reference()
    assert not compare.compare(ref, ref.assign(status=["completed"] * 3 + [""]), ["overrides"]).failed
    drift = compare.compare(ref, ref.assign(status=["completed", "failed", "completed", "x"]), ["overrides"]).drift
    assert list(drift.index) == [("b", "status"), ("d", "status")]
    assert list(drift["reference"]) == ["completed", ""] and list(drift["new"]) == ["failed", "x"]
    assert set(drift["change"]) == {"differs"} and set(drift["tolerance"]) == {"equal"}


def test_the_report_names_every_missing_and_new_row_and_column_and_counts_the_moved_values():
    ref = reference()
    new = ref.drop(index=[1, 2]).drop(columns=["E_after", "clings_0"]).assign(extra=1, more=2)
    new = pd.concat([new, pd.DataFrame({"overrides": ["e", "f"], "job": [4, 5]})], ignore_index=True)
    new.loc[0, "final_tip_x"] = 2.0
    result = compare.compare(ref, new, ["overrides"])
    report = result.report()
    assert listed(report, "missing columns: ") == ["E_after", "clings_0"]
    assert listed(report, "missing rows: ") == ["b", "c"]
    assert listed(report, "new columns (not in the reference, not compared): ") == ["extra", "more"]
    assert listed(report, "new rows (not in the reference, not compared): ") == ["e", "f"]
    assert moved(report) == len(result.drift) == 1


def test_the_report_shows_each_moved_value_on_one_line_to_ten_digits_whatever_the_display_options():
    """A drift of 1e-7 relative is readable in the report: reference and new to 10 decimals; the
    caller's pandas display options (a narrow terminal, few rows) do not cut it."""
    ref = pd.DataFrame({"overrides": [f"model.gamma={g} solver.ds=0.005 scene.obstacles.0.radius=0.5" for g in
                                      range(150)], "final_tip_x": 1.2345678912 + np.arange(150.0)})
    new = ref.assign(final_tip_x=ref["final_tip_x"] + 3e-7 * (1 + ref["final_tip_x"].abs()))
    with pd.option_context("display.width", 40, "display.max_rows", 5, "display.precision", 3,
                           "display.max_colwidth", 10):
        report = compare.compare(ref, new, ["overrides"]).report()
    lines = report.splitlines()
    assert moved(report) == 150
    for key, a, b in zip(ref["overrides"], ref["final_tip_x"], new["final_tip_x"]):
        [line] = [line for line in lines if line.startswith(key + " ")]
        numbers = [float(x) for x in re.findall(r"-?\d+\.\d+(?:e[-+]\d+)?", line[len(key):])]
        assert numbers[:3] == [pytest.approx(a, abs=1e-10), pytest.approx(b, abs=1e-10),
                               pytest.approx(b - a, abs=1e-10)]
        assert "final_tip_x" in line and "rtol 1e-07, atol 1e-10" in line


def test_an_empty_text_key_and_a_missing_one_name_the_same_row():
    """CSV reads an empty cell as missing: a run whose overrides are empty (the default config)
    is the same row in a table read from CSV and in one read from Parquet."""
    ref = pd.DataFrame({"overrides": ["", "model.gamma=4"], "x": [1.0, 2.0]})
    new = ref.assign(overrides=[None, "model.gamma=4"])
    for a, b in ((ref, new), (new, ref)):
        result = compare.compare(a, b, ["overrides"])
        assert not result.failed and not result.new_rows, result.report()
    assert compare.compare(ref, new.assign(x=[1.5, 2.0]), ["overrides"]).drift.index.tolist() == [("", "x")]


def test_agreeing_tables_report_that_they_agree():
    assert compare.compare(reference(), reference(), ["overrides"]).report() == "tables agree"


def key_error(ref: pd.DataFrame, new: pd.DataFrame, key: list[str]) -> str:
    with pytest.raises(compare.KeyColumnError) as error:
        compare.compare(ref, new, key)
    return str(error.value)


def test_a_missing_key_names_the_absent_key_columns_and_some_present_ones():
    wide = reference().assign(**{f"c{i}": i for i in range(20)})
    message = key_error(reference(), wide.drop(columns=["overrides", "job"]), ["overrides", "job"])
    head, columns = re.fullmatch(r"new: no key column (.*) \(columns: (.*), \.\.\.\)", message).groups()
    assert head.split(", ") == ["overrides", "job"]
    shown = columns.split(", ")
    assert 3 <= len(shown) < 20 and shown == [str(c) for c in wide.drop(columns=["overrides", "job"]).columns[:len(shown)]]


@pytest.mark.parametrize("nan_rows", [[1], [0, 2, 3, 5, 7], [0, 2, 3, 5, 7, 8]])
def test_a_nan_key_names_at_most_five_rows_and_says_when_there_are_more(nan_rows):
    ref = pd.DataFrame({"job": np.arange(10.0), "run": 1.5, "x": 1.0})
    new = ref.copy()
    new.loc[nan_rows, "run"] = np.nan
    message = key_error(ref, new, ["job", "run"])
    found = re.fullmatch(r"new: key job, run is NaN in (\d+) of 10 rows \(rows ([^)]*)\); "
                         r".*--key", message)  # ends naming the option that fixes it
    assert found, message
    count, rows = found.groups()
    assert int(count) == len(nan_rows)
    more = len(nan_rows) > 5
    assert rows == ", ".join(map(str, nan_rows[:5])) + (", ..." if more else "")


def test_a_duplicated_key_is_refused_naming_it_even_when_the_rows_differ_elsewhere():
    ref = pd.DataFrame({"a": ["x", "x", "y"], "b": [1, 2, 1], "v": [0.0, 1.0, 2.0]})
    assert not compare.compare(ref, ref, ["a", "b"]).failed
    for name, message in (("new", key_error(ref, ref.assign(b=[1, 1, 1]), ["a", "b"])),
                          ("reference", key_error(ref.assign(b=1), ref, ["a", "b"]))):
        assert message.startswith(f"{name}: key a, b ") and "not unique" in message


def test_the_command_takes_a_comma_separated_key_and_documents_its_arguments(tmp_path, capsys):
    ref = pd.DataFrame({"job": [0, 0, 1], "seed": [1, 2, 1], "final_tip_x": [0.5, 0.6, 0.7]})
    write_table(ref, tmp_path / "ref")
    write_table(ref.assign(final_tip_x=[0.5, 0.6, 0.8]), tmp_path / "new")
    assert compare.main([str(tmp_path / "ref.csv"), str(tmp_path / "ref.parquet"), "--key", "job,seed"]) == 0
    assert compare.main([str(tmp_path / "ref.csv"), str(tmp_path / "new.csv"), "--key", "job,seed"]) == 1
    assert "1 values moved beyond their tolerance:" in capsys.readouterr().out
    with pytest.raises(SystemExit) as done:
        compare.main(["--help"])
    assert done.value.code == 0
    text = " ".join(capsys.readouterr().out.split())
    assert text.startswith("usage: python -m pipeline.tables.compare "), "the command as README gives it"
    assert compare.__doc__.splitlines()[0] in text
    arguments = re.search(r"positional arguments: reference (.*) new (.*) options: .* --key KEY (.*)$", text)
    assert arguments, text
    reference_help, new_help, key_help = arguments.groups()
    assert "(.parquet or .csv)" in reference_help and "(.parquet or .csv)" in new_help
    assert "comma-separated" in key_help and "default: overrides" in key_help
