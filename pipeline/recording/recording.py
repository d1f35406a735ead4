"""A run's Rerun recording (``recording.rrd``), from the run's side: what is recorded, and when.

:class:`RunRecording` starts the writer process (:mod:`pipeline.recording.writer`, which
imports Rerun and writes the file on the other core: its docstring has the
layout of the recording) and feeds it the steps as plain numbers: the metrics
row of every step, and the curve, contact set and mu_k of the steps whose curve
is drawn.  The run's process never imports Rerun; what it pays per step is a
row appended to a buffer, and every ``BATCH`` steps one pickle of the batch
handed to a thread that writes it into the writer's pipe (so a writer still
importing Rerun never holds the solve up).

Levels: ``full`` records the series every step and the curve, contact set and
mu every ``every``-th step (and always at the last step); ``series`` records the
series every step and the curve only at the last step.

Sinks: the file always; with ``live`` also a viewer (:mod:`pipeline.recording.viewer`),
which receives the same stream while the run goes.

The writer is started with the run's stop signals blocked (:func:`pipeline.recording.writer_start.start`), so Ctrl-C or a
SIGTERM sent to the whole job stops the run, which then closes the recording:
:meth:`RunRecording.close` sends the rest, waits for the file to be finished
and raises :class:`RecordingFailed` with the writer's error (a full disk) if it
could not be.  A run killed outright (SIGKILL) closes the writer's input, and
the writer finishes the file with the steps it has received.
"""
from __future__ import annotations

import json
import pickle
import queue
import threading
from pathlib import Path

import numpy as np

from stemsolver import Box, Capsule, ConfigError, Disc, HalfPlane, RunSummary, Scene, StepRecord, Union

from . import writer_start
from ..run.summary import flatten

LEVELS = ("full", "series")
OBSTACLE_COLOR = (140, 110, 80)
#: Steps buffered before they are sent to the writer (a run killed outright loses at most these).
BATCH = 100


class RecordingFailed(Exception):
    """The writer could not finish the recording: the message says why."""


def _quaternion_from_z(u: np.ndarray) -> list[float]:
    """The unit quaternion (x, y, z, w) turning e3 into the unit vector u (about the axis e3 x u)."""
    axis = np.array([-u[1], u[0], 0.0])
    sin = float(np.linalg.norm(axis))
    angle = np.arctan2(sin, u[2])  # accurate near both poles, unlike arccos
    direction = axis / sin if sin > 0 else np.array([1.0, 0.0, 0.0])
    return [*(np.sin(angle / 2) * direction).tolist(), float(np.cos(angle / 2))]


def _capsule_outline(a: np.ndarray, b: np.ndarray, r: float, samples: int = 32) -> np.ndarray:
    """Closed outline of the planar capsule around [a, b]: two half circles joined by sides."""
    u = (b - a) / np.linalg.norm(b - a)
    angle = np.arctan2(u[1], u[0])
    cap = np.linspace(-np.pi / 2, np.pi / 2, samples)
    front = b + r * np.stack((np.cos(angle + cap), np.sin(angle + cap)), axis=1)
    back = a + r * np.stack((np.cos(angle + np.pi + cap), np.sin(angle + np.pi + cap)), axis=1)
    return np.vstack((front, back, front[:1]))


def _half_plane_extent(scene: Scene) -> float:
    """Half-length of the drawn piece of an unbounded boundary: a margin around the bounded shapes."""
    corners = [np.abs(np.stack(o.bounds())) for o in scene.obstacles if np.all(np.isfinite(o.bounds()))]
    reach = max([float(np.max(c)) for c in corners] + [scene.stem.arc_length()])
    return reach + 1.0


def obstacle_drawing(obstacle, extent: float) -> tuple[str, dict]:
    """How one (non-union) obstacle of dimension 2 or 3 is drawn: a Rerun archetype's name and its fields."""
    dim, color = obstacle.dim, OBSTACLE_COLOR
    if isinstance(obstacle, Disc):
        half = [[obstacle.radius] * dim]
        if dim == 2:
            return "Ellipses2D", dict(centers=[obstacle.center], half_sizes=half, colors=color)
        return "Ellipsoids3D", dict(centers=[obstacle.center], half_sizes=half, colors=color, fill_mode="solid")
    if isinstance(obstacle, Box):
        if dim == 2:
            return "Boxes2D", dict(centers=[obstacle.center], half_sizes=[obstacle.half_size], colors=color)
        return "Boxes3D", dict(centers=[obstacle.center], half_sizes=[obstacle.half_size], colors=color,
                               fill_mode="solid")
    if isinstance(obstacle, Capsule):
        a, b = np.asarray(obstacle.a, dtype=float), np.asarray(obstacle.b, dtype=float)
        if dim == 2:
            return "LineStrips2D", dict(strips=[_capsule_outline(a, b, obstacle.radius)], colors=color)
        length = float(np.linalg.norm(b - a))
        return "Capsules3D", dict(lengths=[length], radii=[obstacle.radius], translations=[a],
                                  quaternions=[_quaternion_from_z((b - a) / length)], colors=color, fill_mode="solid")
    if isinstance(obstacle, HalfPlane):
        p = np.asarray(obstacle.point, dtype=float)
        n = np.asarray(obstacle.normal, dtype=float) / np.linalg.norm(obstacle.normal)
        if dim == 2:
            tangent = np.array([-n[1], n[0]])
            return "LineStrips2D", dict(strips=[[p - extent * tangent, p + extent * tangent]], colors=color)
        e1 = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(n, e1)
        quad = p + extent * np.array([e1 + e2, e1 - e2, -e1 - e2, -e1 + e2])
        return "Mesh3D", dict(vertex_positions=quad, triangle_indices=[[0, 1, 2], [0, 2, 3]], albedo_factor=color)
    raise TypeError(f"no drawing for obstacle {type(obstacle).__name__}")


def _obstacle_entities(obstacle, path: str, extent: float):
    """(entity path, archetype name, fields) of an obstacle; a union is drawn part by part."""
    if isinstance(obstacle, Union):
        for j, part in enumerate(obstacle.parts):
            yield from _obstacle_entities(part, f"{path}/{j}", extent)
    else:
        yield path, *obstacle_drawing(obstacle, extent)


class RunRecording:
    """A run's Rerun recording, written to ``path`` by a writer process as the solver streams its steps.

    Parameters
    ----------
    path
        The ``.rrd`` file to write.
    scene
        The scene: its dimension and obstacles (logged once, static).
    effects
        The effects that ran (``RunSummary.effects``); contact streams only with ``contact``.
    config
        The run's config (nested dict), stored as recording properties.
    version
        The package version, stored as a recording property.
    level
        ``full`` or ``series`` (see the module docstring).
    every
        With ``full``, record the curve, contact set and mu every ``every``-th step.
    viewer
        A live viewer (:class:`pipeline.recording.viewer.LiveViewer`) that receives the stream as
        well as the file, or None.
    """

    def __init__(self, path: Path, *, scene: Scene, effects: tuple[str, ...], config: dict,
                 version: str, level: str = "full", every: int = 1, viewer=None):
        if level not in LEVELS:
            raise ConfigError("recording.level", f"unknown level {level!r}",
                              f"choose one of {', '.join(LEVELS)} or off")
        if every < 1:
            raise ConfigError("recording.every", f"{every} < 1", "log the curve at least every step (every >= 1)")
        self.path, self.level, self.every, self.viewer = Path(path), level, int(every), viewer
        self._rows: list[dict[str, float]] = []  # steps not sent yet
        self._shapes: list[tuple] = []           # (step, t, P, chi, mu) of their curves to draw
        self._last: StepRecord | None = None
        self._last_drawn = -1
        self._closed = False
        self._failure: OSError | None = None      # the pipe broke: the writer is gone
        self._process = writer_start.take()  # started early by ``python -m pipeline``, or now
        self._outbox: queue.SimpleQueue[bytes | None] = queue.SimpleQueue()
        self._sender = threading.Thread(target=self._send_all, name="recording", daemon=True)
        self._sender.start()
        extent = _half_plane_extent(scene)
        obstacles = [entity for i, obstacle in enumerate(scene.obstacles)
                     for entity in _obstacle_entities(obstacle, f"/world/obstacles/{i}", extent)]
        # a planar view is framed on the stem and the bounded obstacles (Simulation 2: both discs)
        boxes = [np.stack(o.bounds()) for o in scene.obstacles if scene.dim == 2 and np.all(np.isfinite(o.bounds()))]
        bounds = (np.min([b[0] for b in boxes], axis=0), np.max([b[1] for b in boxes], axis=0)) if boxes else None
        self._post("open", dict(path=str(self.path.resolve()), url=viewer.url if viewer is not None else None,
                                name=str(config.get("experiment", self.path.stem)), config=flatten(config),
                                version=version, dim=scene.dim, effects=tuple(effects), obstacles=obstacles,
                                bounds=bounds))

    def _post(self, kind: str, body) -> None:
        """Queue one message for the writer (pickled here, written to its pipe by the sender thread).

        ``body`` holds only builtins and numpy: an object of :mod:`stemsolver` (a
        ``Status``) would make the writer import the solver to unpickle it, which a short
        run waits for at its close (``benchmarks/ARCHIVE.md``, *Recording overhead, whole processes*).
        """
        self._outbox.put(pickle.dumps((kind, body), protocol=pickle.HIGHEST_PROTOCOL))

    def _send_all(self) -> None:
        """The sender thread: write the queued messages into the writer's stdin until None; a broken pipe
        (the writer died) is kept for :meth:`close` and the rest is dropped."""
        pipe = self._process.stdin
        while (message := self._outbox.get()) is not None:
            if self._failure is None:
                try:
                    pipe.write(message)
                    pipe.flush()
                except OSError as error:
                    self._failure = error
        try:
            pipe.close()
        except OSError:
            pass

    def _send_batch(self) -> None:
        """Hand the buffered steps to the writer."""
        if self._rows or self._shapes:
            self._post("steps", (self._rows, self._shapes))
            self._rows, self._shapes = [], []

    def _draw(self, record: StepRecord) -> None:
        self._shapes.append((record.step, record.t, record.P, record.chi, record.mu))
        self._last_drawn = record.step

    def log_step(self, record: StepRecord, row: dict[str, float] | None = None) -> None:
        """Buffer one step: its series always, its curve when the level and ``every`` ask for it.

        ``row`` is ``record.scalars()`` when the caller has it already (the app's metrics table).
        """
        if self._closed:
            raise RuntimeError(f"{self.path} is closed")
        self._rows.append(record.scalars() if row is None else row)
        if self.level == "full" and record.step % self.every == 0:
            self._draw(record)
        self._last = record
        if len(self._rows) >= BATCH:
            self._send_batch()

    def close(self, summary: RunSummary) -> None:
        """Send what is buffered, the last step's curve if it was skipped and the summary; wait until
        the writer has finished the file (its footer written: ``rerun rrd verify`` passes).

        Idempotent: later calls do nothing.  Raises :class:`RecordingFailed` when the
        writer could not write the file (a full disk) or died.
        """
        if self._closed:
            return
        self._closed = True
        if self._last is not None and self._last_drawn != self._last.step:
            self._draw(self._last)
        self._send_batch()
        self._post("close", dict(status=str(summary.status), message=summary.message, steps=summary.steps,
                                 t_end=summary.t_end, effects=", ".join(summary.effects)))
        self._outbox.put(None)
        self._sender.join()
        answer = self._process.stdout.readline()
        self._process.stdout.close()
        code = self._process.wait()
        if self._failure is not None or not answer:
            raise RecordingFailed(f"the recording writer exited with status {code}")
        error = json.loads(answer)["error"]
        if error:
            raise RecordingFailed(error)

    def linger(self) -> None:
        """Keep a served viewer up until Ctrl-C (:meth:`pipeline.recording.viewer.LiveViewer.linger`); else return."""
        if self.viewer is not None:
            self.viewer.linger()
