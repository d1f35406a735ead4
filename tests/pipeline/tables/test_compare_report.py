"""What ``python -m pipeline.tables.compare`` reports: which rows and columns, what moved and by how much.

docs/sweeps-and-tables.md: it matches the rows of two tables on the parameters
that differ between the runs, compares them with the per-column tolerances of
TOLERANCES, prints an aligned table of what moved and by how much (``--summary``:
a line per column), and exits non-zero on drift, a missing row or a missing
column (and 2, with one line, on an empty cell in a key column).  The numbers of
the drift table are checked against their definitions (change = new -
reference, relative = change / |reference|), the text against the lists it names.
"""
from __future__ import annotations

import re
import warnings

import numpy as np
import pandas as pd
import pytest

from pipeline.studies.reference import REFERENCE
from pipeline.tables import compare
from pipeline.tables.io import read_table, write_table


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


NUMBER = r"-?\d+(?:\.\d+)?(?:e[-+]\d+)?"


def drift_lines(report: str) -> list[str]:
    """The lines of the drift table below its header line."""
    lines = report.splitlines()
    start = next(i for i, line in enumerate(lines) if line.split()[:3] == ["row", "column", "reference"])
    return [line for line in lines[start + 1:] if not line.startswith(("new ", "missing "))]


def test_the_report_shows_each_moved_value_on_one_aligned_line_to_ten_digits_whatever_the_display_options():
    """A drift of 1e-7 relative is readable in the report: reference and new to 10 significant digits;
    long row names are numbered, with a legend, so that every line stays narrow; the columns are
    aligned; the caller's pandas display options (a narrow terminal, few rows) do not cut it."""
    ref = pd.DataFrame({"overrides": [f"model.gamma={g} solver.ds=0.005 scene.obstacles.0.radius=0.5" for g in
                                      range(150)], "final_tip_x": 1.2345678912 + np.arange(150.0)})
    new = ref.assign(final_tip_x=ref["final_tip_x"] + 3e-7 * (1 + ref["final_tip_x"].abs()))
    with pd.option_context("display.width", 40, "display.max_rows", 5, "display.precision", 3,
                           "display.max_colwidth", 10):
        report = compare.compare(ref, new, ["overrides"]).report()
    lines = report.splitlines()
    assert moved(report) == 150
    legend = dict(re.findall(r"^  (#\d+): (.*)$", report, flags=re.MULTILINE))
    table = drift_lines(report)
    assert len(table) == 150 and len({len(line) for line in table}) == 1, "aligned"
    assert max(map(len, lines)) <= 100
    for line in table:
        name, column, a, b, change, relative, tol = re.fullmatch(
            rf"\s*(#\d+)\s+(\S+)\s+({NUMBER})\s+({NUMBER})\s+({NUMBER})\s+({NUMBER})\s+(rtol \S+, atol \S+)", line).groups()
        i = ref.index[ref["overrides"] == legend[name]][0]
        assert column == "final_tip_x" and tol == "rtol 1e-07, atol 1e-10"
        assert float(a) == pytest.approx(ref.final_tip_x[i], rel=1e-9)
        assert float(b) == pytest.approx(new.final_tip_x[i], rel=1e-9)
        assert float(change) == pytest.approx(new.final_tip_x[i] - ref.final_tip_x[i], rel=1e-2)
        assert float(relative) == pytest.approx(float(change) / ref.final_tip_x[i], rel=1e-2)


def test_short_row_names_are_shown_inline_and_a_multi_column_key_as_name_value():
    ref = pd.DataFrame({"model.gamma": [3.0, 4.0], "model.beta": [2.0, 2.0], "x": [1.0, 2.0]})
    ref = pd.concat([ref, ref.assign(**{"model.beta": 1.0})], ignore_index=True)
    report = compare.compare(ref, ref.assign(x=ref.x + 1)).report()
    assert report.splitlines()[0] == "4 rows matched on model.gamma, model.beta"
    assert [line.split()[:3] for line in drift_lines(report)] == [
        ["gamma=3.0", "beta=1.0", "x"], ["gamma=3.0", "beta=2.0", "x"], ["gamma=4.0", "beta=1.0", "x"],
        ["gamma=4.0", "beta=2.0", "x"]]


def test_two_sweeps_that_differ_in_another_override_match_on_the_parameters_that_differ_between_runs():
    """The same gammas at two resolutions: rows match on model.gamma (it differs between the runs of
    a sweep), not on the override strings (which differ in every row); ds is what moved."""
    gammas = [3.0, 4.0, 7.0]
    ref = pd.DataFrame({"experiment": "two_obstacles", "overrides": [f"model.gamma={g} solver.ds=0.02" for g in gammas],
                        "model.gamma": gammas, "solver.ds": 0.02, "final_tip_x": [0.1, 0.2, 0.3], "run": ["0", "1", "2"]})
    new = ref.assign(overrides=[f"model.gamma={g} solver.ds=0.01 recording=off" for g in gammas], **{"solver.ds": 0.01})
    assert compare.default_key(ref, new) == ["model.gamma"]
    result = compare.compare(ref, new)
    assert result.matched == 3 and not result.missing_rows and not result.new_rows
    assert sorted({column for _, column in result.drift.index}) == ["overrides", "solver.ds"]
    assert compare.compare(ref, new, ["overrides"]).missing_rows, "the whole override string shares no row"


def test_the_reference_suite_matches_itself_on_the_default_key_in_narrow_lines():
    """The suite's runs (six experiments and parameter sets) are told apart by the default key; a
    drift of one value in each row is a table of six lines no wider than 120 characters."""
    suite = read_table(REFERENCE)
    key = compare.default_key(suite, suite)
    assert "experiment" in key and "model.gamma" in key and "overrides" not in key
    drifted = suite.assign(final_tip_x=suite.final_tip_x + 1e-3)
    result = compare.compare(suite, drifted)
    assert result.matched == len(suite) and len(result.drift) == len(suite)
    assert max(map(len, result.report().splitlines()[:len(suite) + 10])) <= 120


def test_the_summary_gives_one_line_per_moved_column_with_its_count_and_largest_change():
    ref = reference()
    new = ref.assign(final_tip_x=[1.3, -0.5, 0.5, np.inf], E_after=[1e-7, 2.5e-7, 3e-7, 4e-7])
    result = compare.compare(ref, new, ["overrides"])
    lines = result.summary().splitlines()
    assert lines[1] == "3 values moved beyond their tolerance, in 2 columns:"
    rows = {line.split()[0]: line for line in lines[3:]}
    assert set(rows) == {"final_tip_x", "E_after"}
    assert re.search(r"final_tip_x\s+2 of 4\s+0\.5\s+inf\s+rtol 1e-07, atol 1e-10", rows["final_tip_x"])
    assert re.search(r"E_after\s+1 of 4\s+5e-08\s+0\.25\s+rtol 0\.0001, atol 1e-12", rows["E_after"])


def test_the_command_has_a_summary_mode_with_the_same_exit_status(tmp_path, capsys):
    write_table(reference(), tmp_path / "ref")
    write_table(reference().assign(E_after=[1e-7, 2.5e-7, 3e-7, 4e-7]), tmp_path / "new")
    assert compare.main([str(tmp_path / "ref.parquet"), str(tmp_path / "new.parquet"), "--summary"]) == 1
    out = capsys.readouterr().out
    assert "1 values moved beyond their tolerance, in 1 columns:" in out and "E_after" in out
    assert compare.main([str(tmp_path / "ref.parquet"), str(tmp_path / "ref.parquet"), "--summary"]) == 0


@pytest.mark.parametrize("empty", ["", None])
def test_an_empty_cell_in_a_text_key_is_one_line_and_exit_2(tmp_path, capsys, empty):
    """A run whose overrides are empty (the default config; CSV reads it as missing) cannot be told
    apart by ``--key overrides``: one line naming the row and the fix, exit 2."""
    ref = pd.DataFrame({"overrides": [empty, "model.gamma=4"], "x": [1.0, 2.0]})
    write_table(ref, tmp_path / "ref")
    for suffix in (".csv", ".parquet"):
        table = str(tmp_path / f"ref{suffix}")
        assert compare.main([table, table, "--key", "overrides"]) == 2
        out, err = capsys.readouterr()
        assert not out and err.count("\n") == 1
        assert err.startswith("error: reference: key overrides is empty (NaN or blank) in 1 of 2 rows (rows 0)")
        assert err.rstrip().endswith("choose another --key")


def test_agreeing_tables_report_that_they_agree():
    assert compare.compare(reference(), reference(), ["overrides"]).report().splitlines()[-1] == "tables agree"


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
    found = re.fullmatch(r"new: key job, run is empty \(NaN or blank\) in (\d+) of 10 rows \(rows ([^)]*)\); "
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
    assert compare.DESCRIPTION in text and "``" not in text and ":mod:" not in text, "plain text, no RST"
    arguments = re.search(r"positional arguments: reference (.*) new (.*) options: .* --key KEY (.*) --summary (.*)$",
                          text)
    assert arguments, text
    reference_help, new_help, key_help, summary_help = arguments.groups()
    assert "(.parquet or .csv)" in reference_help and "(.parquet or .csv)" in new_help
    assert "comma-separated" in key_help and "(default: the parameters that differ between the runs" in key_help
    assert "one line per moved column" in summary_help
