"""A run's Rerun recording (``recording.rrd``), from the run's side: what is recorded, and when.

:class:`RunRecording` is a sink of the run (:mod:`pipeline.run.sinks`): it gets
every step's record and metrics row, and the summary at the end.  It keeps the
rows, and the curve, contact set and mu_k of the steps whose curve is drawn, and
every ``BATCH`` steps hands them to the Rerun stream
(:class:`pipeline.recording.writer.StreamWriter`) as columns; Rerun encodes and
writes them from its own native threads while the solve goes on.

Levels: ``full`` records the series every step and the curve, contact set and
mu every ``every``-th step (and always at the last step); ``series`` records the
series every step and the curve only at the last step.

Sinks: the file always; with ``live`` also a viewer (:mod:`pipeline.recording.viewer`),
which receives the same stream while the run goes.

Stops: :meth:`RunRecording.on_close` sends the rest, the summary and the
description's outcome, and finishes the file: after Ctrl-C or SIGTERM the
recording holds the same steps as the tables.  It raises
:class:`RecordingFailed` naming the output that failed (``recording.rrd``: a
full disk, a folder that cannot be written; ``recording.live``: the viewer went
away, the file is complete).  A run killed outright (SIGKILL) leaves a file
without its footer whose steps up to the last batch are readable and verified
by the digest (:mod:`pipeline.recording.writer`).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from stemsolver import ConfigError, RunSummary, Scene, StepBlock, StepRecord
from stemsolver.run.outcomes import outcome_measures
from stemsolver.run.records import divided

from ..run.summary import flatten

LEVELS = ("full", "series")
OBSTACLE_COLOR = (140, 110, 80)
#: Steps buffered before they are sent to the stream (a run killed outright loses at most these).
BATCH = 100
#: The parameters named in the recording's description, with the config key each is read from.
DESCRIBED = (("scene", "scene"), ("model", "model"), ("solver", "solver"))


class RecordingFailed(OSError):
    """An output of the recording could not be written: ``output`` names it (``recording.rrd`` or
    ``recording.live``), the message says why."""

    def __init__(self, output: str, message: str):
        self.output = output
        super().__init__(message)


def _half_plane_extent(scene: Scene) -> float:
    """Half-length of the drawn piece of an unbounded boundary: a margin around the bounded shapes."""
    corners = [np.abs(np.stack(o.bounds())) for o in scene.obstacles if np.all(np.isfinite(o.bounds()))]
    reach = max([float(np.max(c)) for c in corners] + [scene.stem.arc_length()])
    return reach + 1.0


def description(name: str, config: dict) -> str:
    """The markdown that opens the recording's ``/description``: the experiment and its parameters."""
    lines = [f"# {name}", ""]
    for title, key in DESCRIBED:
        values = flatten(config.get(key) or {})
        if values:
            lines += [f"**{title}**", "", *(f"- `{k}` = {v}" for k, v in values.items()), ""]
    return "\n".join(lines) + "\n"


def outcome(summary: RunSummary, measures: dict) -> str:
    """The markdown that ends the description: how the run ended and its outcome measures (Section 7)."""
    lines = ["**status**", "", f"{summary.status}: {summary.message}" if summary.message else str(summary.status),
             "", f"{summary.steps} steps, t = {summary.t_end:.6g}", ""]
    shown = {k: f"{v:.6g}" if isinstance(v, (float, np.floating)) else str(v) for k, v in measures.items()
             if v is not None and not (isinstance(v, (float, np.floating)) and not np.isfinite(v))}
    if shown:
        lines += ["**outcome**", "", *(f"- `{k}` = {v}" for k, v in shown.items()), ""]
    return "\n".join(lines)


class RunRecording:
    """A run's Rerun recording, written to ``path`` as the solver streams its steps: a sink of the run.

    Parameters
    ----------
    path
        The ``.rrd`` file to write.
    scene
        The scene: its dimension and obstacles (logged once, static).
    effects
        The effects that ran (``RunSummary.effects``); contact streams only with ``contact``.
    config
        The run's config (nested dict), stored as recording properties and described in ``/description``.
    version
        The package version, stored as a recording property.
    level
        ``full`` or ``series`` (see the module docstring).
    every
        With ``full``, record the curve, contact set and mu every ``every``-th step.
    viewer
        A live viewer (:class:`pipeline.recording.viewer.LiveViewer`) that receives the stream as
        well as the file, or None.
    bare
        Lay the viewer out without its top panel (menu and driver warnings): for pictures.
    """

    output = "recording.rrd"

    def __init__(self, path: Path, *, scene: Scene, effects: tuple[str, ...], config: dict,
                 version: str, level: str = "full", every: int = 1, viewer=None, bare: bool = False):
        if level not in LEVELS:
            raise ConfigError("recording.level", f"unknown level {level!r}",
                              f"choose one of {', '.join(LEVELS)} or off")
        if every < 1:
            raise ConfigError("recording.every", f"{every} < 1", "log the curve at least every step (every >= 1)")
        from .writer import StreamWriter  # imports rerun

        self.path, self.level, self.every, self.viewer = Path(path), level, int(every), viewer
        self.scene = scene
        self._parts: list[dict[str, np.ndarray]] = []  # the metrics columns of the blocks not sent yet
        self._buffered = 0                              # their steps
        self._shapes: list[tuple] = []           # (step, t, P, chi, mu) of their curves to draw
        self._first: StepRecord | None = None
        self._last: StepRecord | None = None
        self._last_drawn = -1
        self._closed = False
        extent = _half_plane_extent(scene)
        obstacles = [(f"/world/obstacles/{i}{path}", archetype, fields) for i, obstacle in enumerate(scene.obstacles)
                     for path, archetype, fields in obstacle.drawing(extent, OBSTACLE_COLOR)]
        # a planar view is framed on the stem and the bounded obstacles (Simulation 2: both discs)
        boxes = [np.stack(o.bounds()) for o in scene.obstacles if scene.dim == 2 and np.all(np.isfinite(o.bounds()))]
        bounds = (np.min([b[0] for b in boxes], axis=0), np.max([b[1] for b in boxes], axis=0)) if boxes else None
        name = str(config.get("experiment", self.path.stem))
        try:
            self._stream = StreamWriter(str(self.path.resolve()), url=viewer.url if viewer is not None else None,
                                        name=name, config=flatten(config), version=version, dim=scene.dim,
                                        effects=tuple(effects), obstacles=obstacles, bounds=bounds,
                                        description=description(name, config), bare=bare)
        except RuntimeError as error:  # Rerun could not create the file
            raise RecordingFailed(self.output, str(error)) from None

    def _send_batch(self, rest: bool = False) -> None:
        """Hand the buffered steps to the stream: whole batches of :data:`BATCH` steps (their series and
        curves; the others stay buffered), or all of them (``rest``)."""
        rows = self._buffered if rest else self._buffered - self._buffered % BATCH
        if rows or (rest and self._shapes):
            parts, self._parts = divided(self._parts, rows)
            last = parts[-1]["step"][-1] if parts else np.inf
            shapes = [shape for shape in self._shapes if shape[0] <= last]
            self._shapes, self._buffered = self._shapes[len(shapes):], self._buffered - rows
            self._stream.steps(parts, shapes)

    def _draw(self, record: StepRecord) -> None:
        self._shapes.append((record.step, record.t, record.P, record.chi, record.mu))
        self._last_drawn = record.step

    def on_block(self, steps: StepBlock, columns: dict[str, np.ndarray] | None = None) -> None:
        """Buffer a block of steps: their series always, the curve of each step the level and ``every``
        ask for; send the buffer once it holds :data:`BATCH` steps or more.

        ``columns`` is ``steps.columns()`` when the caller has it already (the run makes it once for all sinks).
        """
        if self._closed:
            raise RuntimeError(f"{self.path} is closed")
        self._parts.append(steps.columns() if columns is None else columns)
        self._buffered += len(steps)
        if self.level == "full":
            for i in np.flatnonzero(steps.step % self.every == 0):
                self._draw(steps.record(i))
        self._first = self._first or steps.record(0)
        self._last = steps.record(-1)
        if self._buffered >= BATCH:
            self._send_batch()

    def on_close(self, summary: RunSummary) -> None:
        """Send what is buffered, the last step's curve if it was skipped, the summary and the outcome;
        finish the file (its footer written: ``rerun rrd verify`` passes).

        Idempotent: later calls do nothing.  Raises :class:`RecordingFailed` naming the output that
        could not be written: the file (a full disk) or the live viewer (gone; the file is complete).
        """
        from .writer import LiveViewerLost

        if self._closed:
            return
        self._closed = True
        if self._last is not None and self._last_drawn != self._last.step:
            self._draw(self._last)
        self._send_batch(rest=True)
        measures = (outcome_measures(self._last.P, self.scene.obstacles, initial=self._first.P)
                    if self._last is not None else {})
        try:
            self._stream.close(dict(status=str(summary.status), message=summary.message, steps=summary.steps,
                                    t_end=summary.t_end, effects=", ".join(summary.effects)),
                               outcome(summary, measures))
        except LiveViewerLost as error:
            raise RecordingFailed("recording.live", f"{error}; {self.output} is complete") from None
        except RuntimeError as error:
            raise RecordingFailed(self.output, f"the file could not be written to its end (Rerun: {error})") from None

    def linger(self) -> None:
        """Keep a served viewer up until Ctrl-C (:meth:`pipeline.recording.viewer.LiveViewer.linger`); else return."""
        if self.viewer is not None:
            self.viewer.linger()
