"""The run of a ladder of resolutions (``solver.tolerance``, :mod:`stemsolver.run.ladder`) in the app.

The levels before the planned finest run without the sinks; the planned finest
and any finer one the ladder adds are streamed to the run's sinks (a finer one
replaces the outputs of the one before), so that the outputs are those of the
finest level.  One progress bar shows the ladder: the level, its ds and dt,
over the steps of all the levels.  The levels table ``levels.parquet`` /
``levels.csv`` is written beside the metrics.
"""
from __future__ import annotations

from contextlib import ExitStack

from tqdm import tqdm
from tqdm.contrib.logging import logging_redirect_tqdm

from stemsolver import RunSummary, StepBlock, StepRecord
from stemsolver.run.ladder import Ladder, Level, outcome


class LadderBar:
    """A progress bar over the steps of every level of ``ladder`` (``progress`` None: on a terminal only);
    a sink of the streamed levels, closed by :meth:`close` once the ladder is done."""

    output = None

    def __init__(self, ladder: Ladder, label: str, progress: bool | None):
        self.ladder, self.label = ladder, label
        self._stack = ExitStack()
        self._stack.enter_context(logging_redirect_tqdm())
        self.bar = self._stack.enter_context(
            tqdm(total=0, desc=label, unit="step", disable=None if progress is None else not progress))

    def start(self, steps: int) -> "LadderBar":
        """Show the next level, of ``steps`` records."""
        options = self.ladder.next_options()
        self.bar.total += steps
        self.bar.set_description(f"{self.label} level {len(self.ladder.levels) + 1}/"
                                 f"{max(self.ladder.planned, len(self.ladder.levels) + 1)} "
                                 f"ds={options.ds:.3g} dt={options.step:.3g}")
        return self

    def on_level_block(self, steps: StepBlock) -> None:
        """A block of steps of a level run without the sinks."""
        if steps.step[0] == 0:
            ladder = self.ladder
            self.start(ladder.next_options().size(ladder.scene.stem.birth_time(ladder.model.alpha))[0] + 1)
        self.bar.update(len(steps))

    def on_block(self, steps: StepBlock, columns: dict) -> None:
        self.bar.update(len(steps))

    def on_close(self, summary: RunSummary) -> None:
        pass

    def close(self) -> None:
        self._stack.close()


def level_of(sim, summary: RunSummary, final: StepRecord | None, cpu_seconds: float) -> Level:
    """The ladder's level of a streamed run."""
    done = summary.status == "completed" and final is not None
    return Level(sim.options.ds, sim.options.step, str(summary.status), summary.steps, cpu_seconds,
                 final.P if done else None, outcome(final.P, sim.scene.obstacles) if done else ())
