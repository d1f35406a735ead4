"""Reading and writing the pipeline's tables, atomically.

A finished table is written to a temporary name in its own directory and moved
into place with :func:`os.replace`, so a killed run leaves either the previous
file or the complete new one, never a half-written table that reads as
complete.  The per-step table of a run grows as the run goes
(:class:`GrowingTable`): its rows reach ``<name>.partial.csv`` :data:`FLUSH_ROWS`
rows at a time, so a run killed outright (SIGKILL, out of memory) loses at most
that many steps and those of the blocks of steps not yet flushed.  Its rows go from the buffer into one Arrow table
a flush, written as CSV lines by pyarrow (pandas' CSV writer formats each float in
Python and cost more than the solver's step) and kept in memory for the Parquet
file, written once when the table is finished (so no Parquet file is ever half
written; it costs a run what a row group a flush did).  A kill can tear the flush being written (the
kernel stops a large write between pages), so the partial CSV may end in a line
cut short: :func:`read_csv` reads the whole lines only.  Arrow's CSV writes an
integral float without its ".0", so a CSV table is read back with the declared
type of each metric column (:func:`read_csv`).
``summary.json`` is strict JSON (:func:`strict`).

A temporary file is named after its file and its process, ``.<name>.<pid>.tmp``.
One that a process killed outright (SIGKILL) leaves is taken away by the next
process that writes the same file (:func:`sweep_stale`): only one whose process
is no longer alive, so a writer at work beside it keeps its own.
"""
from __future__ import annotations

import glob
import json
import math
import os
from io import BytesIO
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.csv as pacsv
import pyarrow.parquet as pq

from stemsolver.run.records import divided

from .metrics import FLOAT_COLUMNS

FORMATS = (".parquet", ".csv")
PARTIAL = ".partial.csv"  # the suffix of a growing table's CSV
FLUSH_ROWS = 200  # rows held in memory before they are appended: the most a killed run can lose


def _atomic(path: Path, write) -> None:
    """Call ``write(tmp)`` on a temporary file next to ``path``, then rename it to ``path``."""
    sweep_stale(path)
    tmp = _temporary(path)
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _temporary(path: Path) -> Path:
    return path.with_name(f".{path.name}.{os.getpid()}.tmp")


def alive(pid: int) -> bool:
    """Whether process ``pid`` exists (one of another user counts: it cannot be told apart from a live writer)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass
    return True


def sweep_stale(path: Path) -> list[Path]:
    """Remove the temporaries of ``path`` (``.<name>.<pid>.tmp``) whose process is no longer alive; those removed."""
    path = Path(path)
    prefix = f".{path.name}."
    stale = [tmp for tmp in path.parent.glob(f"{glob.escape(prefix)}*.tmp")
             if (pid := tmp.name[len(prefix):-len(".tmp")]).isdigit() and not alive(int(pid))]
    for tmp in stale:
        tmp.unlink(missing_ok=True)
    return stale


def write_table(table: pd.DataFrame, stem: Path, formats: tuple[str, ...] = FORMATS) -> None:
    """Write ``table`` as ``stem.parquet`` and ``stem.csv`` (for people), or only the given ``formats``."""
    writers = {".parquet": lambda tmp: table.to_parquet(tmp, index=False),
               ".csv": lambda tmp: table.to_csv(tmp, index=False)}
    for suffix in formats:
        _atomic(Path(stem).with_suffix(suffix), writers[suffix])


class GrowingTable:
    """A table written while its rows arrive, finished as ``stem.parquet`` and ``stem.csv``.

    Rows arrive one by one (:meth:`append`) or as columns (:meth:`extend`: a block of steps) and are buffered;
    the caller appends them to ``stem.partial.csv`` (:meth:`flush`, ``flush_rows`` rows at a time) whenever
    :attr:`full` (``flush_rows`` rows or more), and :meth:`finish` appends the rest.  The partial CSV is
    readable at any moment by :func:`read_csv`, with the columns of the first rows in the order they first
    appear (a column that starts later is left out; a row without a value of a column holds a null there).
    The rows flushed are kept as Arrow tables; :meth:`finish` writes them as ``stem.parquet`` and renames the
    CSV into place.
    The partial file is created exclusively: two runs cannot grow the same table.
    A flush that fails (a full disk) cuts the partial CSV back to its last whole
    flush, so that it stays a table of the first :attr:`rows_kept` rows.
    """

    def __init__(self, stem: Path, flush_rows: int = FLUSH_ROWS):
        self.stem, self.flush_rows = Path(stem), flush_rows
        self.partial = self.stem.with_name(self.stem.name + PARTIAL)
        self._parts: list[dict] = []  # the buffered rows: columns of equal length a part
        self._buffered = 0
        self._columns: list[str] | None = None
        self._csv_fd: int | None = None
        self._schema = None
        self._batches: list[pa.Table] = []  # the rows flushed, for the Parquet file
        self.finished = False
        self.rows_kept = 0  # rows in the partial CSV after its last whole flush

    def append(self, row: dict) -> None:
        """Buffer one row (column: value)."""
        self.extend({column: [value] for column, value in row.items()})

    def extend(self, columns: dict) -> None:
        """Buffer the rows of ``columns`` (column: its values, arrays or lists of one length)."""
        self._parts.append(columns)
        self._buffered += len(next(iter(columns.values())))

    @property
    def full(self) -> bool:
        return self._buffered >= self.flush_rows

    def flush(self, rest: bool = False) -> None:
        """Append the buffered rows to the partial CSV in whole flushes of ``flush_rows`` rows, or all of them
        (``rest``), and keep them for the Parquet file; the others stay buffered."""
        rows = self._buffered if rest else self._buffered - self._buffered % self.flush_rows
        if not rows:
            return
        parts, left = divided(self._parts, rows)
        if self._columns is None:  # the columns of the first rows, in the order they first appear
            self._columns = list(dict.fromkeys(column for part in self._parts for column in part))
        batch = pa.table({column: self._column(parts, column) for column in self._columns}, schema=self._schema)
        if self._schema is None:  # a column without a value in the first rows holds numbers
            self._schema = pa.schema([pa.field(f.name, pa.float64()) if pa.types.is_null(f.type) else f
                                      for f in batch.schema])
            batch = batch.cast(self._schema)
            self._csv_fd = os.open(self.partial, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        lines = pa.BufferOutputStream()
        pacsv.write_csv(batch, lines, pacsv.WriteOptions(include_header=not self.rows_kept, quoting_header="none"))
        kept = os.lseek(self._csv_fd, 0, os.SEEK_CUR)
        try:
            write_all(self._csv_fd, lines.getvalue())
        except OSError:
            os.ftruncate(self._csv_fd, kept)  # this flush's rows, whole or in part, go: a shorter file fits
            os.lseek(self._csv_fd, kept, os.SEEK_SET)
            raise
        self._batches.append(batch)
        self.rows_kept += rows
        self._parts, self._buffered = left, self._buffered - rows

    @staticmethod
    def _column(parts: list[dict], column: str) -> pa.Array:
        """The values of ``column`` in ``parts``, part after part, null in the rows of a part without it."""
        values = [np.asarray(part[column]) if column in part else None for part in parts]
        if all(v is not None for v in values):
            return pa.array(np.concatenate(values) if len(values) > 1 else values[0])
        given = next((v for v in values if v is not None), np.empty(0, dtype=object))
        sizes = [len(next(iter(part.values()))) for part in parts]
        filled = np.concatenate([v if v is not None else np.zeros(n, dtype=given.dtype) for v, n in zip(values, sizes)])
        return pa.array(filled, mask=np.repeat([v is None for v in values], sizes))

    def finish(self) -> None:
        """Write what is left, the Parquet file, and rename the CSV into place (nothing when it has no rows)."""
        try:
            self.flush(rest=True)
        finally:
            self._close()
        if self._columns is not None:
            _atomic(self.stem.with_suffix(".parquet"), lambda tmp: pq.write_table(pa.concat_tables(self._batches), tmp))
            os.replace(self.partial, self.stem.with_suffix(".csv"))
            self.finished = True

    def _close(self) -> None:
        if self._csv_fd is not None:
            os.close(self._csv_fd)
        self._csv_fd = None

    def abandon(self) -> None:
        """After a write error: close the partial CSV and keep it (a Parquet file is only ever written whole)."""
        self._close()

    def read(self, columns: list[str]) -> pd.DataFrame:
        """The given columns of every row written so far (empty when none was)."""
        if self.finished:
            return pd.read_parquet(self.stem.with_suffix(".parquet"), columns=columns)
        if self.partial.exists() and self.partial.stat().st_size:
            return read_csv(self.partial)[[c for c in self._columns if c in columns]]
        return pd.DataFrame(columns=columns, dtype=float)


def write_all(fd: int, data) -> None:
    """Write all of ``data`` to the file descriptor ``fd`` (``os.write`` may write a part: at a size limit, the part
    that fits, and the next call raises)."""
    view, done = memoryview(data), 0
    while done < len(view):
        done += os.write(fd, view[done:])


def read_table(path: Path) -> pd.DataFrame:
    """A table written by :func:`write_table`, from its ``.parquet`` or ``.csv`` file."""
    path = Path(path)
    if path.suffix not in FORMATS:
        raise ValueError(f"{path}: not a table (give a {' or '.join(FORMATS)} file)")
    return pd.read_parquet(path) if path.suffix == ".parquet" else read_csv(path)


def read_csv(path: Path) -> pd.DataFrame:
    """A CSV table, its metric columns with their declared type: an integral float is written without its
    ".0" (:class:`GrowingTable`), which alone would read as an integer column.  Of a partial table
    (``<name>.partial.csv``) the whole lines only: a kill may have torn its last flush, which then ends in a
    line cut short."""
    path = Path(path)
    data = path.read_bytes()
    if path.name.endswith(PARTIAL) and not data.endswith(b"\n"):
        data = data[:data.rfind(b"\n") + 1]
        if not data:  # torn in its header: no row, no column
            return pd.DataFrame()
    header = pd.read_csv(BytesIO(data), nrows=0).columns
    return pd.read_csv(BytesIO(data), dtype={column: float for column in header if column in FLOAT_COLUMNS})


def strict(value):
    """``value`` with every non-finite float (NaN, +-inf) replaced by None: JSON null."""
    if isinstance(value, dict):
        return {k: strict(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [strict(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write_json(row: dict, path: Path) -> None:
    """Write one summary row as indented strict JSON (NaN and infinities as ``null``)."""
    path = Path(path)

    def write(tmp):
        with open(tmp, "w") as f:
            json.dump(strict(row), f, indent=2, allow_nan=False)
            f.write("\n")

    _atomic(path, write)


def read_json(path: Path) -> dict:
    with open(path) as f:
        return json.load(f)
