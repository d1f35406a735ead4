"""``python -m pipeline.tables.compare REFERENCE NEW``: has a table drifted from its reference?

Rows are matched by key columns.  By default the key is the parameters that
differ between the runs: the ``experiment`` and parameter columns
(``scene.*``, ``model.*``, ``solver.*``, ``recording.*``) that take more than
one value within either table, so two sweeps over the same values match row by
row whatever else their overrides say; a per-step metrics table is matched by
``step``.  ``--key`` names the columns instead (``--key overrides``: the whole
override string).  Every column of the reference must be in the new table and
every row of the reference must be there.  Numbers may move within the
tolerance of their column, :data:`TOLERANCES` (declared with each metric in
:mod:`pipeline.tables.metrics`; the first pattern that matches a column wins);
anything else must be equal.  Wall-time columns (:data:`IGNORED`) are not
compared.

The report is an aligned table of what moved, one line per value (reference,
new, change, relative change, tolerance); ``--summary`` gives one line per
column instead (how many rows moved, the largest change).

Exit status: 0 when the tables agree, 1 on drift or a missing row or column,
2 when a table cannot be read, lacks a key column, or has a key cell that is
empty (one line).
"""
from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass, field
from fnmatch import fnmatchcase
from pathlib import Path

import numpy as np
import pandas as pd

from ..config.schema import PARAMETER_GROUPS
from .io import read_table
from .metrics import TOLERANCES  # column pattern: (rtol, atol), declared with each metric

DESCRIPTION = ("Has a table drifted from its reference? Matches the rows of two tables and prints the values "
               "that moved beyond their column's tolerance. Exit status 0: the tables agree; 1: drift, or a missing "
               "row or column; 2: a table cannot be read or its key is missing, empty or not unique.")
IGNORED = ("seconds_*", "run", "version")  # wall times, where a run was written, the package version
#: A row is named by its key values when they fit in this many characters, else by a number and a legend.
LABEL_WIDTH = 32


def tolerance(column: str) -> tuple[float, float]:
    """(rtol, atol) of ``column``: the first matching pattern of :data:`TOLERANCES`."""
    return next(tol for pattern, tol in TOLERANCES.items() if fnmatchcase(column, pattern))


def ignored(column: str) -> bool:
    return any(fnmatchcase(column, pattern) for pattern in IGNORED)


class KeyColumnError(ValueError):
    pass


def _labels(column: pd.Series) -> pd.Series:
    """A key column as text: numbers as floats (an int column matches a float one), "" where empty."""
    if pd.api.types.is_numeric_dtype(column) and not pd.api.types.is_bool_dtype(column):
        return column.astype(float).astype(str).where(column.notna(), "")
    return column.astype("string").fillna("")


def parameter_columns(table: pd.DataFrame) -> list[str]:
    """The columns that say what a run is: ``experiment`` and the parameters of :data:`PARAMETER_GROUPS`."""
    return [c for c in table.columns if c == "experiment" or str(c).split(".")[0] in PARAMETER_GROUPS]


def default_key(reference: pd.DataFrame, new: pd.DataFrame) -> list[str]:
    """The parameters that differ between the runs: the columns of :func:`parameter_columns` common to
    both tables that take more than one value in either; else ``step`` (a per-step table), ``experiment``
    or ``overrides`` (one run each)."""
    common = [c for c in parameter_columns(reference) if c in new.columns]
    varying = [c for c in common if max(_labels(t[c]).nunique() for t in (reference, new)) > 1]
    if varying:
        return varying
    for fallback in ("step", "experiment", "overrides"):
        if fallback in reference.columns and fallback in new.columns:
            return [fallback]
    raise KeyColumnError("no parameter columns and no step column to match the rows by; give --key COLUMNS")


@dataclass
class Comparison:
    """What differs between a reference table and a new one, rows named by ``key``."""

    key: list[str] = field(default_factory=list)
    names: list[str] = field(default_factory=list)  # the key columns that name a row in the report
    missing_columns: list[str] = field(default_factory=list)
    new_columns: list[str] = field(default_factory=list)
    missing_rows: list = field(default_factory=list)
    new_rows: list = field(default_factory=list)
    drift: pd.DataFrame = field(default_factory=pd.DataFrame)
    matched: int = 0

    @property
    def failed(self) -> bool:
        return bool(self.missing_columns or self.missing_rows or len(self.drift))

    def label(self, row) -> str:
        """A row's name: its key value, or ``name=value`` for each column of :attr:`names`."""
        values = dict(zip(self.key, row if isinstance(row, tuple) else (row,)))
        if len(self.key) == 1:
            return str(values[self.key[0]])
        return " ".join(f"{column.split('.')[-1]}={values[column]}" for column in self.names)

    def _names(self, rows) -> tuple[dict, list[str]]:
        """Each row's name in the report, and the legend lines when the names are too long to repeat."""
        names = {row: self.label(row) for row in rows}
        if all(len(name) <= LABEL_WIDTH for name in names.values()):
            return names, []
        numbered = {row: f"#{i}" for i, row in enumerate(rows, 1)}
        return numbered, [f"  {numbered[row]}: {names[row]}" for row in rows]

    def header(self) -> list[str]:
        if len(self.key) == len(self.names):
            lines = [f"{self.matched} rows matched on {', '.join(self.key)}"]
        else:
            lines = [f"{self.matched} rows matched on {len(self.key)} columns, named by {', '.join(self.names)}"]
        if self.missing_columns:
            lines.append(f"missing columns: {', '.join(self.missing_columns)}")
        if self.missing_rows:
            lines.append(f"missing rows: {', '.join(map(self.label, self.missing_rows))}")
        return lines

    def footer(self) -> list[str]:
        lines = []
        if self.new_columns:
            lines.append(f"new columns (not in the reference, not compared): {', '.join(self.new_columns)}")
        if self.new_rows:
            lines.append(f"new rows (not in the reference, not compared): {', '.join(map(self.label, self.new_rows))}")
        return lines

    def report(self) -> str:
        """Every moved value on a line of an aligned table."""
        lines = self.header()
        if len(self.drift):
            moved = [(entry[:-1] if len(entry) > 2 else entry[0], entry[-1]) for entry in self.drift.index]
            names, legend = self._names(list(dict.fromkeys(row for row, _ in moved)))
            lines.append(f"{len(self.drift)} values moved beyond their tolerance:")
            lines += legend
            table = pd.DataFrame({
                "row": [names[row] for row, _ in moved], "column": [column for _, column in moved],
                "reference": self.drift["reference"].map(_value), "new": self.drift["new"].map(_value),
                "change": self.drift["change"].map(_short), "relative": self.drift["relative"].map(_short),
                "tolerance": self.drift["tolerance"]})
            lines.append(table.to_string(index=False))
        return "\n".join([*lines, *self.footer(), *([] if self.failed else ["tables agree"])])

    def summary(self) -> str:
        """One line per moved column: rows moved of those matched, the largest change and relative change."""
        lines = self.header()
        if len(self.drift):
            by_column = self.drift.reset_index(level="column").groupby("column", sort=False)
            table = pd.DataFrame({
                "column": list(by_column.groups),
                "rows moved": [f"{len(group)} of {self.matched}" for _, group in by_column],
                "largest change": [_short(_largest(group["change"])) for _, group in by_column],
                "largest relative": [_short(_largest(group["relative"])) for _, group in by_column],
                "tolerance": [group["tolerance"].iloc[0] for _, group in by_column]})
            lines.append(f"{len(self.drift)} values moved beyond their tolerance, in {len(table)} columns:")
            lines.append(table.to_string(index=False))
        return "\n".join([*lines, *self.footer(), *([] if self.failed else ["tables agree"])])


def _value(v) -> str:
    """A compared value: numbers to 10 significant digits (a drift of 1e-7 relative shows), text as is."""
    return f"{v:.10g}" if isinstance(v, (float, np.floating)) else str(v)


def _short(v) -> str:
    """A change: 3 significant digits; text (``differs``) as is; nothing for NaN."""
    if isinstance(v, (float, np.floating)):
        return "" if np.isnan(v) else f"{v:.3g}"
    return str(v)


def _largest(values: pd.Series):
    """The value of largest magnitude of a numeric change column (its text, ``differs``, else)."""
    numbers = pd.to_numeric(values, errors="coerce")
    return values.iloc[0] if numbers.isna().all() else float(numbers.loc[numbers.abs().idxmax()])


def naming_columns(key: list[str], rows: pd.Index) -> list[str]:
    """The fewest key columns, ``experiment`` first, that tell the ``rows`` apart (greedily)."""
    frame = rows.to_frame(index=False) if len(key) > 1 else pd.DataFrame({key[0]: list(rows)})
    names: list[str] = []
    for column in sorted(key, key=lambda c: c != "experiment"):
        if frame[names + [column]].drop_duplicates().shape[0] > (frame[names].drop_duplicates().shape[0] if names else 1):
            names.append(column)
        if frame[names].drop_duplicates().shape[0] == len(frame):
            break
    return names or key[:1]


def keyed(table: pd.DataFrame, key: list[str], name: str, empty_cells: bool = False) -> pd.DataFrame:
    """``table`` indexed and sorted by its key columns; an empty key cell is refused unless
    ``empty_cells`` (the default key: a parameter a run does not have, such as a second obstacle)."""
    absent = [k for k in key if k not in table.columns]
    if absent:
        raise KeyColumnError(f"{name}: no key column {', '.join(absent)} (columns: {', '.join(map(str, table.columns[:8]))}, ...)")
    labels = {k: _labels(table[k]) for k in key}
    empty = table.index[pd.DataFrame(labels).eq("").any(axis=1)]
    if len(empty) and not empty_cells:
        raise KeyColumnError(f"{name}: key {', '.join(key)} is empty (NaN or blank) in {len(empty)} of {len(table)} rows "
                             f"(rows {', '.join(map(str, empty[:5]))}{', ...' if len(empty) > 5 else ''}); "
                             "give every row a key, or choose another --key")
    if pd.DataFrame(labels).duplicated().any():
        raise KeyColumnError(f"{name}: key {', '.join(key)} is not unique")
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


def compare(reference: pd.DataFrame, new: pd.DataFrame, key: list[str] | None = None) -> Comparison:
    """Compare ``new`` against ``reference``, rows matched by ``key`` (default: :func:`default_key`)."""
    chosen = default_key(reference, new) if key is None else key
    ref, cur = (keyed(t, chosen, name, empty_cells=key is None) for t, name in ((reference, "reference"), (new, "new")))
    rows = ref.index.intersection(cur.index)
    result = Comparison(
        key=chosen, names=naming_columns(chosen, ref.index.union(cur.index)), matched=len(rows),
        missing_columns=[c for c in ref.columns if c not in cur.columns and not ignored(c)],
        new_columns=[c for c in cur.columns if c not in ref.columns and not ignored(c)],
        missing_rows=[k for k in ref.index if k not in cur.index],
        new_rows=[k for k in cur.index if k not in ref.index])
    columns = [c for c in ref.columns if c in cur.columns and not ignored(c)]
    moved = [column_drift(c, ref.loc[rows, c], cur.loc[rows, c]) for c in columns]
    moved = [m for m in moved if len(m)]
    if moved:
        result.drift = pd.concat(moved)
    return result


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m pipeline.tables.compare", description=DESCRIPTION)
    parser.add_argument("reference", type=Path, help="the reference table (.parquet or .csv)")
    parser.add_argument("new", type=Path, help="the table to check (.parquet or .csv)")
    parser.add_argument("--key", default=None,
                        help="comma-separated key columns (default: the parameters that differ between the runs, "
                             "or step for per-step tables)")
    parser.add_argument("--summary", action="store_true", help="one line per moved column instead of one per value")
    args = parser.parse_args(argv)
    try:
        result = compare(read_table(args.reference), read_table(args.new), args.key.split(",") if args.key else None)
    except (OSError, ValueError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    print(result.summary() if args.summary else result.report())
    return 1 if result.failed else 0


if __name__ == "__main__":
    sys.exit(main())
