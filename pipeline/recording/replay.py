"""Read a run's recording back: its per-step metrics table, final curve and properties.

Usage::

    python -m pipeline.recording.replay <run>/recording.rrd [--all] [--rows N]

prints the first and last rows of the per-step metrics table held by the
recording (the series of :mod:`pipeline.recording.recording`, one row per
step) and a summary (how the run ended, the steps, the range of each column);
``--all`` prints every row.  The recording is read with Rerun's dataframe API
through a local server bound to 127.0.0.1.

The numbers are never wrong: the table read back must have the SHA-256 digest
that the run stored (:class:`pipeline.recording.writer.MetricsDigest`, property
``digest``, with the number of rows it covers), so a damaged payload cannot pass
as data.  A recording without its RRD footer (its run was killed outright) is
read up to the rows its last digest covers, and says so.  A file that is
missing, empty, not an RRD at all, damaged (unreadable, or its numbers do not
match the digest) or written by another program (no digest) stops with one
line on stderr and exit status 2 (Rerun's own log lines on it are kept off
stderr while the file is read).  Rerun's Arrow reader trusts the offsets in a
chunk, and a damaged one makes it panic, which ends the process that decodes
it: so a recording is decoded first by ``rerun rrd verify``, in a process of
its own (:func:`decodable`), and read here only if that process did not crash.
"""
from __future__ import annotations

import argparse
import os
import re
import signal
import subprocess
import sys
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

import numpy as np
import pandas as pd
import rerun as rr
import rerun_bindings

from ..tables.metrics import INTEGER_COLUMNS, METRICS
from .viewer import rerun_binary
from .writer import metrics_digest

SCALARS = ":Scalars:scalars"
STEM = "/world/stem"
DIGEST = "property:digest:metrics_sha256"
DIGEST_ROWS = "property:digest:rows"


class RecordingError(Exception):
    """A recording that cannot be read: the message is one line saying why."""


#: How a recording without its footer is named: the steps it holds are those of a killed run.
INCOMPLETE = "has no RRD footer (its run was killed, or the file was cut)"


def check(path: Path) -> bool:
    """Whether ``path`` is a finished RRD file (it has its footer); raise :class:`RecordingError` if it is
    missing, empty or its footer is damaged."""
    if not path.is_file():
        raise RecordingError(f"{path}: no such file")
    if path.stat().st_size == 0:
        raise RecordingError(f"{path}: an empty file, not a recording")
    try:
        return bool(rerun_bindings.check_for_rrd_footer(str(path)))
    except Exception as error:  # a damaged footer fails its checksum
        raise RecordingError(f"{path}: damaged recording: {_one_line(error)}") from None


def decodable(path: Path) -> None:
    """Raise :class:`RecordingError` if Rerun's decoder crashes on the recording: ``rerun rrd verify`` decodes
    every chunk of it in a process of its own (a damaged offset in a chunk makes Rerun's Arrow reader panic,
    which in this process would abort it).  What the check finds otherwise (a missing footer, a file that is
    not an RRD) is left to the reading, which names it."""
    done = subprocess.run([rerun_binary(), "rrd", "verify", str(path)], capture_output=True, text=True)
    if done.returncode in (0, 1):  # verified, or errors found and reported: no crash
        return
    panic = re.search(r"panicked at '([^']*)'", done.stderr) or re.search(r"panicked at [^\n]*:\n([^\n]+)", done.stderr)
    why = (panic.group(1) if panic else f"killed by {signal.Signals(-done.returncode).name}" if done.returncode < 0
           else f"exit status {done.returncode}")
    raise RecordingError(f"{path}: damaged recording: Rerun's decoder crashes on it ({why[:160]})")


def _one_line(error: Exception) -> str:
    """The first line of an error's message."""
    return next((line.strip() for line in str(error).splitlines() if line.strip()), type(error).__name__)


@contextmanager
def dataset(path: Path) -> Iterator:
    """The recording as a one-segment catalog dataset, served on 127.0.0.1 while in use."""
    path = Path(path)
    complete = check(path)
    decodable(path)
    try:
        server = rr.server.Server(host="127.0.0.1", datasets={"run": [str(path)]})
    except Exception as error:  # whatever Rerun raises on a file it cannot load
        raise RecordingError(f"{path}: unreadable recording{'' if complete else ' (' + INCOMPLETE + ')'}: "
                             f"{_one_line(error)}") from None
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
        segments = data.segment_table().to_pandas()
    except Exception as error:
        raise RecordingError(f"unreadable recording: {_one_line(error)}") from None
    if segments.empty:
        raise RecordingError("unreadable recording: it holds no recording")
    return segments.iloc[0]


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


@dataclass
class Replay:
    """What a recording holds: its metrics ``table``, its ``properties`` and whether it is ``complete``
    (it has its RRD footer)."""

    table: pd.DataFrame
    properties: dict[str, dict]
    complete: bool


def _properties(segment: pd.Series) -> dict[str, dict]:
    groups: dict[str, dict] = {}
    for col, cell in segment.items():
        if str(col).startswith("property:"):
            _, group, key = str(col).split(":", 2)
            values = np.asarray(cell).tolist()
            groups.setdefault(group, {})[key] = values[0] if len(values) == 1 else values
    return groups


def read(path: Path) -> Replay:
    """The recording at ``path``, its numbers checked against its digest.

    The table's columns: ``step``, ``t`` (model time, float) and one column per
    recorded series, named as in ``StepRecord.scalars()``; a step without a value
    (``seconds_*`` at step 0) holds NaN.  Of a recording without its footer
    (:data:`INCOMPLETE`), the rows its digest covers.
    """
    path = Path(path)
    with dataset(path) as data:
        complete = bool(rerun_bindings.check_for_rrd_footer(str(path)))
        try:
            segment = _segment(data)
        except RecordingError as error:
            raise RecordingError(f"{path}: {error}{'' if complete else ' (the file ' + INCOMPLETE + ')'}") from None
        expected, rows = segment.get(DIGEST), segment.get(DIGEST_ROWS)
        if expected is None and not complete:
            raise RecordingError(f"{path}: {INCOMPLETE} and holds no verified steps")
        if expected is None:
            raise RecordingError(f"{path}: not a stemgrowth recording (no metrics digest): written by another "
                                 "program, or by a stemgrowth older than the digest")
        table = _table(_read(data, ["/series/**"]))
    if rows is not None and int(np.asarray(rows).ravel()[0]) < len(table):
        # a killed run: the rows after its last digest may be partly there
        table = table.iloc[:int(np.asarray(rows).ravel()[0])]
        table = table.loc[:, table.notna().any() | table.columns.isin(["step", "t"])]
    if metrics_digest(table) != str(np.asarray(expected).ravel()[0]):
        raise RecordingError(f"{path}: damaged recording: its metrics do not match the digest stored when it "
                             "was written")
    for name in INTEGER_COLUMNS:
        if name in table and table[name].notna().all():
            table[name] = table[name].astype(np.int64)
    return Replay(table, _properties(segment), complete)


def metrics_table(path: Path) -> pd.DataFrame:
    """The per-step metrics table held by the recording (:func:`read`)."""
    return read(path).table


def final_curve(path: Path) -> np.ndarray:
    """The stem's nodes P (n + 1, d) at the last step the recording drew it."""
    with dataset(path) as data:
        raw = _read(data, [STEM])
    column = f"{STEM}:LineStrips{'2D' if f'{STEM}:LineStrips2D:strips' in raw else '3D'}:strips"
    strips = raw.sort_values("step")[column].dropna()
    return np.stack(strips.iloc[-1][0])


def properties(path: Path) -> dict[str, dict]:
    """The recording's properties, ``{group: {key: value}}`` (``config``, ``version``, ``summary``, ``digest``)."""
    with dataset(path) as data:
        return _properties(_segment(data))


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


def summary_lines(replay: Replay, path: Path) -> list[str]:
    """How the run ended, how many steps the recording holds, and the range of each column."""
    table, summary = replay.table, replay.properties.get("summary", {})
    lines = [f"{path}: {summary.get('status', 'no status')}"
             + (f" ({summary['message']})" if summary.get("message") else "")
             + ("" if replay.complete else f"; the file {INCOMPLETE}")]
    if len(table):
        lines.append(f"{len(table)} steps, step {table['step'].iloc[0]} to {table['step'].iloc[-1]}, "
                     f"t {table['t'].iloc[0]:.6g} to {table['t'].iloc[-1]:.6g}")
        ranges = pd.DataFrame({"min": table.min(), "max": table.max()}).drop(index=["step", "t"])
        lines += ["", ranges.to_string(float_format=lambda v: f"{v:.6g}")]
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m pipeline.recording.replay",
                                     description="Print the per-step metrics held by a run's recording: its first "
                                                 "and last rows and a summary, or every row.",
                                     formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    parser.add_argument("recording", type=Path, help="a run's recording.rrd")
    parser.add_argument("--all", action="store_true", help="print every row, and no summary")
    parser.add_argument("--rows", type=int, default=5, metavar="N", help="rows printed from each end")
    args = parser.parse_args(argv)
    if args.rows < 1:
        parser.error(f"--rows: {args.rows} < 1; give at least 1")
    try:
        with quiet_stderr():
            replay = read(args.recording)
    except RecordingError as error:
        print(f"replay: {error}", file=sys.stderr)
        return 2
    table = replay.table
    try:
        if args.all or len(table) <= 2 * args.rows:
            print(table.to_string(index=False))
        else:
            head, tail = table.head(args.rows), table.tail(args.rows)
            text = pd.concat([head, tail]).to_string(index=False).splitlines()
            print("\n".join([*text[:1 + args.rows], f"... {len(table) - 2 * args.rows} rows ...", *text[1 + args.rows:]]))
        if not args.all:
            print("\n".join(["", *summary_lines(replay, args.recording)]))
        if not replay.complete:
            print(f"replay: note: {args.recording} {INCOMPLETE}: {len(table)} steps read", file=sys.stderr)
    except BrokenPipeError:  # the reader stopped early (| head): not an error
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    return 0


if __name__ == "__main__":
    sys.exit(main())
