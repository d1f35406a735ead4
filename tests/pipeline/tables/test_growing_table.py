"""The table files of a run (``pipeline.tables.io``) as the module promises them.

A finished table holds exactly the rows given, in order, as columns only (no
index column), in Parquet and CSV alike; a growing table is readable at any
moment from its partial CSV, keeps the columns of its first rows, and leaves no
temporary file behind, after ``finish`` or ``abandon``; a failed write leaves the
previous file and raises the writer's own error.
"""
from __future__ import annotations

import json
import os

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.tables.io import FORMATS, GrowingTable, read_table, write_json, write_table


def rows(start: int, stop: int) -> list[dict]:
    return [{"step": i, "t": 0.1 * i, "E_after": 1e-7 * i, "label": f"s{i}"} for i in range(start, stop)]


def grow(table: GrowingTable, new: list[dict]) -> None:
    """Append rows as the app does: a flush whenever the buffer is full."""
    for row in new:
        table.append(row)
        if table.full:
            table.flush()


def test_a_table_is_written_as_its_columns_only_in_both_formats(tmp_path):
    table = pd.DataFrame({"overrides": ["a", "b", "c", "d"], "x": [1.0, 2.0, 3.0, 4.0]}).iloc[[3, 1]]
    write_table(table, tmp_path / "t")
    for suffix in FORMATS:
        pd.testing.assert_frame_equal(read_table(tmp_path / f"t{suffix}"), table.reset_index(drop=True))
    write_table(table, tmp_path / "only", formats=(".csv",))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["only.csv", "t.csv", "t.parquet"]


def test_a_write_that_fails_before_its_file_exists_raises_its_own_error(tmp_path, monkeypatch):
    def refuses(self, path, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(pd.DataFrame, "to_parquet", refuses)
    with pytest.raises(KeyboardInterrupt):
        write_table(pd.DataFrame({"x": [1]}), tmp_path / "t")
    assert list(tmp_path.iterdir()) == []


def test_a_file_that_is_not_a_table_is_named_with_the_formats_that_are(tmp_path):
    with pytest.raises(ValueError) as error:
        read_table(tmp_path / "summary.json")
    message = str(error.value)
    assert message.startswith(f"{tmp_path / 'summary.json'}: not a table")
    assert " or ".join(FORMATS) in message


def test_summary_json_is_indented_one_key_a_line(tmp_path):
    row = {"status": "completed", "steps": 3, "max_E_after": None, "tip": 1.5}
    write_json(row, tmp_path / "summary.json")
    lines = (tmp_path / "summary.json").read_text().splitlines()
    assert lines[0] == "{" and lines[-1] == "}" and len(lines) == len(row) + 2
    assert all(line.startswith("  \"") for line in lines[1:-1])
    assert json.loads("\n".join(lines)) == row


def test_a_growing_table_is_readable_while_it_grows_and_finished_holds_every_row(tmp_path):
    table = GrowingTable(tmp_path / "metrics", flush_rows=3)
    assert not table.finished
    empty = table.read(["step", "t"])
    assert list(empty.columns) == ["step", "t"] and len(empty) == 0
    grow(table, rows(0, 7))
    partial = table.read(["t", "step"])
    assert sorted(partial.columns) == ["step", "t"] and list(partial["step"]) == list(range(6))
    assert (tmp_path / "metrics.partial.csv").read_text().count("step,t,E_after,label") == 1
    grow(table, rows(7, 11))
    table.finish()
    assert table.finished
    expected = pd.DataFrame(rows(0, 11))
    for suffix in FORMATS:
        pd.testing.assert_frame_equal(read_table(tmp_path / f"metrics{suffix}"), expected)
    pd.testing.assert_frame_equal(table.read(["E_after", "step"]), expected[["step", "E_after"]], check_like=True)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["metrics.csv", "metrics.parquet"]


def test_a_partial_table_torn_by_a_kill_reads_as_its_whole_rows(tmp_path):
    table = GrowingTable(tmp_path / "metrics", flush_rows=4)
    grow(table, rows(0, 8))
    partial = tmp_path / "metrics.partial.csv"
    lines = partial.read_bytes().splitlines(keepends=True)
    torn = b"".join(lines[:6]) + lines[6][:7]  # header, rows 0-4 and row 5 cut inside its t: "5,0.5"
    partial.write_bytes(torn)
    pd.testing.assert_frame_equal(read_table(partial), pd.DataFrame(rows(0, 5)))
    pd.testing.assert_frame_equal(table.read(["step", "E_after"]), pd.DataFrame(rows(0, 5))[["step", "E_after"]])
    partial.write_bytes(b"".join(lines[:6]))  # torn just after a line: all of it is whole
    assert list(read_table(partial)["step"]) == list(range(5))
    partial.write_bytes(lines[0][:3])  # torn in the header
    assert read_table(partial).empty
    whole = tmp_path / "table.csv"  # a finished table's last line counts without its newline
    whole.write_bytes(torn)
    assert list(read_table(whole)["step"]) == list(range(6))


def test_a_growing_table_keeps_the_columns_and_types_of_its_first_rows(tmp_path):
    table = GrowingTable(tmp_path / "metrics", flush_rows=2)
    grow(table, rows(0, 2))
    later = [{"step": 2, "t": 0.2, "E_after": 0.0, "label": None, "extra": 1.0},
             {"step": 3, "t": 0.3, "label": None}]  # no E_after, no label: the columns stay those of the first rows
    grow(table, later)
    table.finish()
    for suffix in FORMATS:
        got = read_table(tmp_path / f"metrics{suffix}")
        assert list(got.columns) == ["step", "t", "E_after", "label"]
        assert list(got["step"]) == [0, 1, 2, 3] and got["E_after"].isna().tolist() == [False] * 3 + [True]
        assert got["label"].isna().tolist() == [False, False, True, True]
    schema = pq.read_schema(tmp_path / "metrics.parquet")
    assert str(schema.field("label").type) in ("string", "large_string")


def test_a_table_without_rows_writes_nothing(tmp_path):
    table = GrowingTable(tmp_path / "metrics")
    table.finish()
    assert not table.finished and list(tmp_path.iterdir()) == []
    assert len(table.read(["step"])) == 0
    GrowingTable(tmp_path / "other").abandon()
    assert list(tmp_path.iterdir()) == []


def test_after_a_write_error_abandon_keeps_the_partial_csv_and_drops_the_temporary_parquet(tmp_path, monkeypatch):
    table = GrowingTable(tmp_path / "metrics", flush_rows=2)
    grow(table, rows(0, 5))
    replace = os.replace

    def full_disk(src, dst):
        if str(dst).endswith(".parquet"):
            raise OSError(28, "No space left on device")
        replace(src, dst)

    monkeypatch.setattr(os, "replace", full_disk)
    with pytest.raises(OSError):
        table.finish()
    table.abandon()
    assert [p.name for p in tmp_path.iterdir()] == ["metrics.partial.csv"]
    assert list(read_table(tmp_path / "metrics.partial.csv")["step"]) == list(range(5))
    assert list(table.read(["step"])["step"]) == list(range(5))
    np.testing.assert_array_equal(pd.read_csv(tmp_path / "metrics.partial.csv").columns, list(rows(0, 1)[0]))


@settings(max_examples=40, deadline=None)
@given(sizes=st.lists(st.integers(1, 9), min_size=1, max_size=12), flush_rows=st.integers(1, 7),
       missing=st.sets(st.integers(0, 11)))
def test_blocks_of_columns_make_the_table_their_rows_make_in_flushes_of_whole_flush_rows(sizes, flush_rows, missing):
    """Rows given as blocks of columns (as a run's blocks of steps give them) make, in CSV and Parquet, the table
    the same rows make one by one; a block without a column holds nulls there; each flush appends exactly
    ``flush_rows`` rows, the close the rest."""
    import tempfile
    from pathlib import Path

    total = sum(sizes)
    every = [{"step": i, "t": 0.1 * i, "E_after": 1e-7 * i, "label": f"s{i}"} for i in range(total)]
    blocks, first = [], 0
    for b, size in enumerate(sizes):
        block = {column: [row[column] for row in every[first:first + size]] for column in every[0]}
        block["step"], block["t"] = np.array(block["step"]), np.array(block["t"])
        if b in missing and b:  # the first block has every column: they are the table's
            del block["E_after"]
            for row in every[first:first + size]:
                row["E_after"] = None
        blocks.append(block)
        first += size
    with tempfile.TemporaryDirectory() as folder:
        by_rows, by_blocks = GrowingTable(Path(folder) / "rows"), GrowingTable(Path(folder) / "blocks", flush_rows)
        for row in every:
            by_rows.append(row)
        given_rows = 0
        for block in blocks:
            by_blocks.extend(block)
            given_rows += len(block["step"])
            if by_blocks.full:
                by_blocks.flush()
                assert by_blocks.rows_kept % flush_rows == 0 and 0 <= given_rows - by_blocks.rows_kept < flush_rows
        by_rows.finish()
        by_blocks.finish()
        assert by_blocks.rows_kept == total
        assert (Path(folder) / "blocks.csv").read_bytes() == (Path(folder) / "rows.csv").read_bytes()
        for suffix in FORMATS:
            pd.testing.assert_frame_equal(read_table(Path(folder) / f"blocks{suffix}"),
                                          read_table(Path(folder) / f"rows{suffix}"))
        assert pq.read_schema(Path(folder) / "blocks.parquet") == pq.read_schema(Path(folder) / "rows.parquet")
