"""Where a run's records go: the sinks of :func:`pipeline.run.experiment.run_experiment`.

A run streams each step's record to every sink, and closes them with the run's
summary.  A sink is anything with the two methods of :class:`Sink`; the run
knows no sink by name.  The sinks of a run are the metrics table
(:class:`MetricsTable`), the recording (:class:`pipeline.recording.recording.RunRecording`),
the progress bar (:class:`ProgressBar`) and the summary's extremes over the
steps (:class:`Extremes`).  A sink that fails with an ``OSError`` (a full disk,
a read-only folder) is given up by the run and named in the summary's
``output_errors``; the others go on.
"""
from __future__ import annotations

from pathlib import Path
from typing import Protocol

from stemsolver import RunSummary, StepRecord


class Sink(Protocol):
    """A consumer of a run's records.

    ``output``: the name of what it writes, as ``output_errors`` names it
    (``metrics``, ``recording.rrd``), or None for a sink that writes nothing.
    ``on_step`` gets every step's record and its metrics row
    (``record.scalars()``, made once per step for all sinks); ``on_close`` the
    summary, once, also after a failure or a stop signal.
    """

    output: str | None

    def on_step(self, record: StepRecord, row: dict) -> None: ...

    def on_close(self, summary: RunSummary) -> None: ...
