"""Read a run's recording back: its per-step metrics table, final curve and properties.

Usage::

    python -m pipeline.replay <run>/recording.rrd

prints the per-step metrics table held by the recording (the series of
:mod:`pipeline.recording`, one row per step).  The recording is read with
Rerun's dataframe API through a local server bound to 127.0.0.1.  A file that
is missing, empty, truncated (no RRD footer: the writer never finished) or not
an RRD at all stops with one line on stderr and exit status 2.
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

from .recording import PLOTS

SCALARS = ":Scalars:scalars"
STEM = "/world/stem"
INTEGER_COLUMNS = ("nodes", "contacts", "pushout_iterations")


class RecordingError(Exception):
    """A recording that cannot be read: the message is one line saying why."""


def check(path: Path) -> None:
    """Raise :class:`RecordingError` unless ``path`` is a finished RRD file (it has its footer)."""
    if not path.is_file():
        raise RecordingError(f"{path}: no such file")
    if not rerun_bindings.check_for_rrd_footer(str(path)):
        raise RecordingError(f"{path}: not a complete recording (no RRD footer: truncated, corrupt "
                             "or still being written)")


@contextmanager
def dataset(path: Path) -> Iterator:
    """The recording as a one-segment catalog dataset, served on 127.0.0.1 while in use."""
    path = Path(path)
    check(path)
    with rr.server.Server(host="127.0.0.1", datasets={"run": [str(path)]}) as server:
        yield server.client().get_dataset("run")


def _read(data, contents: list[str]) -> pd.DataFrame:
    try:
        return data.filter_contents(contents).reader(index="step").to_pandas()
    except ValueError as error:  # the server could not load any step from the file
        raise RecordingError(f"unreadable recording: {error}") from None


def _column_order(name: str) -> tuple[int, str]:
    names = list(PLOTS)
    return (names.index(name), "") if name in names else (len(names), name)


def metrics_table(path: Path) -> pd.DataFrame:
    """The per-step metrics table held by the recording.

    Columns: ``step``, ``t`` (model time, float) and one column per recorded
    series, named as in ``StepRecord.scalars()``; a step without a value
    (``seconds_*`` at step 0) holds NaN.
    """
    with dataset(path) as data:
        raw = _read(data, ["/series/**"])
    series = {col: col[:-len(SCALARS)].rsplit("/", 1)[1] for col in raw.columns if col.endswith(SCALARS)}
    table = pd.DataFrame({"step": raw["step"].to_numpy(dtype=np.int64),
                          "t": raw["t"].dt.total_seconds().to_numpy()})
    for col, name in sorted(series.items(), key=lambda item: _column_order(item[1])):
        table[name] = [np.nan if cell is None else float(cell[0]) for cell in raw[col]]
    for name in INTEGER_COLUMNS:
        if name in table and table[name].notna().all():
            table[name] = table[name].astype(np.int64)
    return table.sort_values("step", ignore_index=True)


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
        row = data.segment_table().to_pandas().iloc[0]
    groups: dict[str, dict] = {}
    for col, cell in row.items():
        if str(col).startswith("property:"):
            _, group, key = str(col).split(":", 2)
            values = np.asarray(cell).tolist()
            groups.setdefault(group, {})[key] = values[0] if len(values) == 1 else values
    return groups


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m pipeline.replay", description=__doc__.splitlines()[0])
    parser.add_argument("recording", type=Path, help="a run's recording.rrd")
    args = parser.parse_args(argv)
    try:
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
