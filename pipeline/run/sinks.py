"""Where a run's records go: the sinks of :func:`pipeline.run.experiment.run_experiment`.

A run streams its steps to every sink, a block of steps at a time
(:class:`stemsolver.run.records.StepBlock`: its metrics as columns, its records made only for a sink that
asks), and closes them with the run's summary.  A sink is anything with the two methods of :class:`Sink`; the run
knows no sink by name.  The sinks of a run are the metrics table
(:class:`MetricsTable`), the recording (:class:`pipeline.recording.recording.RunRecording`),
the progress bar (:class:`ProgressBar`) and the summary's extremes over the
steps (:class:`Extremes`).  A sink that fails with an ``OSError`` (a full disk,
a read-only folder) is given up by the run and named in the summary's
``output_errors``; the others go on.
"""
from __future__ import annotations

from contextlib import ExitStack
from pathlib import Path
from typing import Callable, Protocol

import numpy as np
import pandas as pd
from tqdm import tqdm
from tqdm.contrib.logging import logging_redirect_tqdm

from stemsolver import RunSummary, StepBlock, StepRecord

from ..tables.io import GrowingTable
from ..tables.metrics import EXTREMES


class Sink(Protocol):
    """A consumer of a run's steps.

    ``output``: the name of what it writes, as ``output_errors`` names it
    (``metrics``, ``recording.rrd``), or None for a sink that writes nothing.
    ``on_block`` gets every block of steps in turn and its metrics rows as columns
    (``steps.columns()``, made once per block for all sinks); ``on_close`` the
    summary, once, also after a failure or a stop signal.
    """

    output: str | None

    def on_block(self, steps: StepBlock, columns: dict[str, np.ndarray]) -> None: ...

    def on_close(self, summary: RunSummary) -> None: ...


class MetricsTable:
    """The per-step metrics table ``metrics.parquet`` / ``metrics.csv`` (:class:`pipeline.tables.io.GrowingTable`):
    rows reach ``metrics.partial.csv`` after the block that makes ``FLUSH_ROWS`` steps or more buffered, and
    are renamed into place at the close."""

    output = "metrics"

    def __init__(self, out: Path):
        self.table = GrowingTable(Path(out) / "metrics")

    def on_block(self, steps: StepBlock, columns: dict[str, np.ndarray]) -> None:
        self.table.extend(columns)
        if self.table.full:
            self._write(self.table.flush)

    def on_close(self, summary: RunSummary) -> None:
        self._write(self.table.finish)

    def _write(self, write: Callable[[], None]) -> None:
        """``write()``; on a write error the table is abandoned (its partial CSV kept, cut to whole
        flushes) and the error says which steps it keeps."""
        try:
            write()
        except OSError as error:
            self.table.abandon()
            kept = self.table.rows_kept
            raise OSError(error.errno, f"{error.strerror or error}; {self.table.partial.name} keeps "
                                       + (f"steps 0-{kept - 1}" if kept else "no step")) from error


class ProgressBar:
    """A progress bar over the steps (``progress`` None: on a terminal only), with the log lines above it."""

    output = None

    def __init__(self, total: int, label: str, progress: bool | None):
        self._stack = ExitStack()
        self._stack.enter_context(logging_redirect_tqdm())
        self.bar = self._stack.enter_context(
            tqdm(total=total, desc=label, unit="step", disable=None if progress is None else not progress))

    def on_block(self, steps: StepBlock, columns: dict[str, np.ndarray]) -> None:
        self.bar.update(len(steps))

    def on_close(self, summary: RunSummary) -> None:
        self._stack.close()


class Extremes:
    """The first and last record of a run and the summary's reductions over its steps
    (:data:`pipeline.tables.metrics.EXTREMES`), kept in memory as the steps arrive."""

    output = None

    def __init__(self):
        self.initial: StepRecord | None = None
        self.final: StepRecord | None = None
        self._columns: dict[str, list[np.ndarray]] = {column: [] for column, _ in EXTREMES.values()}

    def on_block(self, steps: StepBlock, columns: dict[str, np.ndarray]) -> None:
        self.initial = self.initial or steps.record(0)
        self.final = steps.record(-1)
        for column, values in self._columns.items():
            values.append(columns[column])

    def on_close(self, summary: RunSummary) -> None:
        pass

    def reductions(self) -> dict:
        """``{summary column: max or sum over the steps}``, NaN for a run without steps."""
        return {name: getattr(pd.Series(np.concatenate(self._columns[column])), how)() if self.final is not None
                else float("nan") for name, (column, how) in EXTREMES.items()}
