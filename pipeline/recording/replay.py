"""Read a run's recording back: its per-step metrics table, final curve and properties.

Usage::

    python -m pipeline.recording.replay <run>/recording.rrd

prints the per-step metrics table held by the recording (the series of
:mod:`pipeline.recording.recording`, one row per step).  The recording is read with
Rerun's dataframe API through a local server bound to 127.0.0.1.

The numbers are never wrong: the table read back must have the SHA-256 digest
that the writer stored at close (:func:`pipeline.recording.writer.metrics_digest`,
property ``digest``), so a damaged payload cannot pass as data.  A file that is
missing, empty, truncated (no RRD footer: the writer never finished), not an
RRD at all, damaged (unreadable, or its numbers do not match the digest) or
written by another program (no digest) stops with one line on stderr and exit
status 2 (Rerun's own log lines on it are kept off stderr while the file is read).
"""
from __future__ import annotations

import argparse
import os
import sys
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

import numpy as np
import pandas as pd
import rerun as rr
import rerun_bindings

from ..tables.metrics import INTEGER_COLUMNS, METRICS
from .writer import metrics_digest

SCALARS = ":Scalars:scalars"
STEM = "/world/stem"
DIGEST = "property:digest:metrics_sha256"


class RecordingError(Exception):
    """A recording that cannot be read: the message is one line saying why."""


def check(path: Path) -> None:
    """Raise :class:`RecordingError` unless ``path`` is a finished RRD file (it has its footer)."""
    if not path.is_file():
        raise RecordingError(f"{path}: no such file")
    try:
        complete = rerun_bindings.check_for_rrd_footer(str(path))
    except Exception as error:  # a damaged footer fails its checksum
        raise RecordingError(f"{path}: damaged recording: {_one_line(error)}") from None
    if not complete:
        raise RecordingError(f"{path}: not a complete recording (no RRD footer: truncated, corrupt "
                             "or still being written)")


def _one_line(error: Exception) -> str:
    """The first line of an error's message."""
    return next((line.strip() for line in str(error).splitlines() if line.strip()), type(error).__name__)


@contextmanager
def dataset(path: Path) -> Iterator:
    """The recording as a one-segment catalog dataset, served on 127.0.0.1 while in use."""
    path = Path(path)
    check(path)
    try:
        server = rr.server.Server(host="127.0.0.1", datasets={"run": [str(path)]})
    except Exception as error:  # whatever Rerun raises on a file it cannot load
        raise RecordingError(f"{path}: unreadable recording: {_one_line(error)}") from None
    with server:
        try:
            data = server.client().get_dataset("run")
        except Exception as error:
            raise RecordingError(f"{path}: unreadable recording: {_one_line(error)}") from None
        yield data


def _read(data, contents: list[str]) -> pd.DataFrame:
    try:
        return data.filter_contents(contents).reader(index="step").to_pandas()
    except Exception as error:  # whatever Rerun raises on bytes it cannot decode
        raise RecordingError(f"unreadable recording: {_one_line(error)}") from None


def _column_order(name: str) -> tuple[int, str]:
    names = [metric.name for metric in METRICS]
    return (names.index(name), "") if name in names else (len(names), name)


def _segment(data) -> pd.Series:
    """The recording's row of the segment table (its properties)."""
    try:
        return data.segment_table().to_pandas().iloc[0]
    except Exception as error:
        raise RecordingError(f"unreadable recording: {_one_line(error)}") from None


def _table(raw: pd.DataFrame) -> pd.DataFrame:
    """The metrics table of the raw series columns (values as float, before the integer columns)."""
    if not {"step", "t"} <= set(raw.columns):
        raise RecordingError("not a stemgrowth recording: it has no `step` and `t` timelines")
    series = {col: col[:-len(SCALARS)].rsplit("/", 1)[1] for col in raw.columns if col.endswith(SCALARS)}
    table = pd.DataFrame({"step": raw["step"].to_numpy(dtype=np.int64),
                          "t": raw["t"].to_numpy().astype("timedelta64[ns]").astype(np.int64) / 1e9})
    for col, name in sorted(series.items(), key=lambda item: _column_order(item[1])):
        table[name] = [np.nan if cell is None or len(cell) != 1 else float(cell[0]) for cell in raw[col]]
    return table.sort_values("step", ignore_index=True)


def metrics_table(path: Path) -> pd.DataFrame:
    """The per-step metrics table held by the recording.

    Columns: ``step``, ``t`` (model time, float) and one column per recorded
    series, named as in ``StepRecord.scalars()``; a step without a value
    (``seconds_*`` at step 0) holds NaN.
    """
    with dataset(path) as data:
        expected = _segment(data).get(DIGEST)
        if expected is None:
            raise RecordingError(f"{path}: not a stemgrowth recording (no metrics digest): written by another "
                                 "program, or by a stemgrowth older than the digest")
        table = _table(_read(data, ["/series/**"]))
    if metrics_digest(table) != str(np.asarray(expected).ravel()[0]):
        raise RecordingError(f"{path}: damaged recording: its metrics do not match the digest stored when it "
                             "was written")
    for name in INTEGER_COLUMNS:
        if name in table and table[name].notna().all():
            table[name] = table[name].astype(np.int64)
    return table


def final_curve(path: Path) -> np.ndarray:
    """The stem's nodes P (n + 1, d) at the last step the recording drew it."""
    with dataset(path) as data:
        raw = _read(data, [STEM])
    column = f"{STEM}:LineStrips{'2D' if f'{STEM}:LineStrips2D:strips' in raw else '3D'}:strips"
    strips = raw.sort_values("step")[column].dropna()
    return np.stack(strips.iloc[-1][0])


def properties(path: Path) -> dict[str, dict]:
    """The recording's properties, ``{group: {key: value}}`` (``config``, ``version``, ``summary``)."""
    with dataset(path) as data:
        row = _segment(data)
    groups: dict[str, dict] = {}
    for col, cell in row.items():
        if str(col).startswith("property:"):
            _, group, key = str(col).split(":", 2)
            values = np.asarray(cell).tolist()
            groups.setdefault(group, {})[key] = values[0] if len(values) == 1 else values
    return groups


@contextmanager
def quiet_stderr() -> Iterator[None]:
    """File descriptor 2 goes to the null device in this block: Rerun's own log lines (its
    server logs an ERROR with a trace and metadata on a damaged file) stay off the terminal."""
    sys.stderr.flush()
    saved = os.dup(2)
    null = os.open(os.devnull, os.O_WRONLY)
    os.dup2(null, 2)
    os.close(null)
    try:
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m pipeline.recording.replay", description=__doc__.splitlines()[0])
    parser.add_argument("recording", type=Path, help="a run's recording.rrd")
    args = parser.parse_args(argv)
    try:
        with quiet_stderr():
            table = metrics_table(args.recording)
    except RecordingError as error:
        print(f"replay: {error}", file=sys.stderr)
        return 2
    try:
        print(table.to_string(index=False))
    except BrokenPipeError:  # the reader stopped early (| head): not an error
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    return 0


if __name__ == "__main__":
    sys.exit(main())
