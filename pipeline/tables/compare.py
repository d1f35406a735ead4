"""``python -m pipeline.tables.compare REFERENCE NEW``: has a table drifted from its reference?

Rows are matched by the key columns (``--key``, default ``overrides``: a run
is named by what it changed); every column of the reference must be in the new
table and every row of the reference must be there.  Numbers may move within
the tolerance of their column, :data:`TOLERANCES` (declared with each metric in
:mod:`pipeline.tables.metrics`; the first pattern that matches a column wins); anything else must be
equal.  Wall-time columns (:data:`IGNORED`) are not compared.

Exit status: 0 when the tables agree, 1 on drift or a missing row or column
(with a readable diff of what moved and by how much), 2 when a table cannot be
read or lacks a key column (one line).
"""
from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass, field
from fnmatch import fnmatchcase
from pathlib import Path

import numpy as np
import pandas as pd

from .metrics import TOLERANCES  # column pattern: (rtol, atol), declared with each metric
from .io import read_table

IGNORED = ("seconds_*", "run", "version")  # wall times, where a run was written, the package version


def tolerance(column: str) -> tuple[float, float]:
    """(rtol, atol) of ``column``: the first matching pattern of :data:`TOLERANCES`."""
    return next(tol for pattern, tol in TOLERANCES.items() if fnmatchcase(column, pattern))


def ignored(column: str) -> bool:
    return any(fnmatchcase(column, pattern) for pattern in IGNORED)


class KeyColumnError(ValueError):
    pass


@dataclass
class Comparison:
    """What differs between a reference table and a new one."""

    missing_columns: list[str] = field(default_factory=list)
    new_columns: list[str] = field(default_factory=list)
    missing_rows: list = field(default_factory=list)
    new_rows: list = field(default_factory=list)
    drift: pd.DataFrame = field(default_factory=pd.DataFrame)

    @property
    def failed(self) -> bool:
        return bool(self.missing_columns or self.missing_rows or len(self.drift))

    def report(self) -> str:
        lines = []
        if self.missing_columns:
            lines.append(f"missing columns: {', '.join(self.missing_columns)}")
        if self.missing_rows:
            lines.append(f"missing rows: {', '.join(map(str, self.missing_rows))}")
        if len(self.drift):
            lines.append(f"{len(self.drift)} values moved beyond their tolerance:")
            with pd.option_context("display.width", 200, "display.max_colwidth", 60, "display.max_rows", 200,
                                   "display.precision", 10):
                lines.append(self.drift.to_string())
        if self.new_columns:
            lines.append(f"new columns (not in the reference, not compared): {', '.join(self.new_columns)}")
        if self.new_rows:
            lines.append(f"new rows (not in the reference, not compared): {', '.join(map(str, self.new_rows))}")
        return "\n".join(lines) if lines else "tables agree"


def keyed(table: pd.DataFrame, key: list[str], name: str) -> pd.DataFrame:
    """``table`` indexed and sorted by its key columns."""
    absent = [k for k in key if k not in table.columns]
    if absent:
        raise KeyColumnError(f"{name}: no key column {', '.join(absent)} (columns: {', '.join(map(str, table.columns[:8]))}, ...)")
    numeric = [k for k in key if pd.api.types.is_numeric_dtype(table[k]) and not pd.api.types.is_bool_dtype(table[k])]
    empty = table.index[table[numeric].isna().any(axis=1)] if numeric else []
    if len(empty):
        raise KeyColumnError(f"{name}: key {', '.join(numeric)} is NaN in {len(empty)} of {len(table)} rows "
                             f"(rows {', '.join(map(str, empty[:5]))}{', ...' if len(empty) > 5 else ''}); "
                             "give every row a key, or choose another --key")
    if table.duplicated(key).any():
        raise KeyColumnError(f"{name}: key {', '.join(key)} is not unique")
    # numbers as floats (an int column in one table matches a float one in the other); "" for a
    # missing text key (CSV reads an empty cell as NaN)
    labels = {k: table[k].astype(float).astype(str) if k in numeric else table[k].astype("string").fillna("") for k in key}
    return table.assign(**labels).set_index(key).sort_index()


def _numeric(a: pd.Series, b: pd.Series) -> bool:
    return all(pd.api.types.is_numeric_dtype(s) and not pd.api.types.is_bool_dtype(s) for s in (a, b))


def column_drift(column: str, ref: pd.Series, new: pd.Series) -> pd.DataFrame:
    """The rows where ``new`` moved from ``ref`` beyond the column's tolerance."""
    if _numeric(ref, new):
        a, b = ref.astype(float).to_numpy(), new.astype(float).to_numpy()
        rtol, atol = tolerance(column)
        bad = ~np.isclose(b, a, rtol=rtol, atol=atol, equal_nan=True)
        a, b = a[bad], b[bad]
        with np.errstate(divide="ignore", invalid="ignore"):
            change = b - a
            relative = change / np.abs(a)
        moved = pd.DataFrame({"reference": a, "new": b, "change": change, "relative": relative,
                              "tolerance": f"rtol {rtol:g}, atol {atol:g}"}, index=ref.index[bad])
    else:
        a, b = ref.astype("string").fillna(""), new.astype("string").fillna("")  # CSV reads "" as NA
        bad = (a != b).to_numpy()
        moved = pd.DataFrame({"reference": a[bad], "new": b[bad], "change": "differs", "relative": np.nan,
                              "tolerance": "equal"}, index=ref.index[bad])
    return moved.assign(column=column).set_index("column", append=True)


def compare(reference: pd.DataFrame, new: pd.DataFrame, key: list[str]) -> Comparison:
    """Compare ``new`` against ``reference``, rows matched by ``key``."""
    ref, cur = keyed(reference, key, "reference"), keyed(new, key, "new")
    result = Comparison(
        missing_columns=[c for c in ref.columns if c not in cur.columns and not ignored(c)],
        new_columns=[c for c in cur.columns if c not in ref.columns and not ignored(c)],
        missing_rows=[k for k in ref.index if k not in cur.index],
        new_rows=[k for k in cur.index if k not in ref.index])
    rows = ref.index.intersection(cur.index)
    columns = [c for c in ref.columns if c in cur.columns and not ignored(c)]
    moved = [column_drift(c, ref.loc[rows, c], cur.loc[rows, c]) for c in columns]
    moved = [m for m in moved if len(m)]
    if moved:
        result.drift = pd.concat(moved)
    return result


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m pipeline.tables.compare", description=__doc__.splitlines()[0])
    parser.add_argument("reference", type=Path, help="the reference table (.parquet or .csv)")
    parser.add_argument("new", type=Path, help="the table to check (.parquet or .csv)")
    parser.add_argument("--key", default="overrides", help="comma-separated key columns (default: overrides)")
    args = parser.parse_args(argv)
    try:
        result = compare(read_table(args.reference), read_table(args.new), args.key.split(","))
    except (OSError, ValueError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    print(result.report())
    return 1 if result.failed else 0


if __name__ == "__main__":
    sys.exit(main())
