"""The process that writes a run's Rerun recording (``recording.rrd``): ``python -m pipeline.recording.writer``.

A run does not write its recording itself: :class:`pipeline.recording.recording.RunRecording`
starts this module as a child process, which imports Rerun, owns the
``RecordingStream`` and writes the file (and streams to a live viewer) on the
other core while the solve goes on.  Importing Rerun, opening
the stream, the blueprint, the digest and the closing flush are then off the
run's critical path; the run only pickles the steps' numbers into a pipe.

Layout of the recording (entity paths), for a planar (2D) or spatial (3D) scene:

``/world/obstacles/<i>``
    The obstacles Omega, logged once as static (drawn by
    :func:`pipeline.recording.recording.obstacle_drawing`): discs (balls) as ellipses
    (ellipsoids), boxes as boxes, capsules as an outline (a capsule), a
    half-plane (half-space) as a stretch of its boundary line (a large quad).
``/world/stem``
    The grown part P(t, [0, t]) as a line strip.
``/world/contact``
    The contact set chi(t) (nodes touching Omega after the push-out (pig)) as
    points on the curve, of area proportional to their mass of mu_k.
``/mu``
    The measure mu_k of (410) along arc length: a bar chart of the point masses
    at the contact nodes' arc lengths s_j (with empty bars at the root and the
    tip, so the axis spans the stem).
``/series/<plot>/<name>``
    One scalar time series per column of ``StepRecord.scalars()`` (E before
    and after the push-out (Ego), ||omega||_L2 and _Linf (59), mu mass (mubo),
    energy (E33), push-out iterations, |k| drift, length, tip, seconds per
    phase; declared in :mod:`pipeline.tables.metrics`), styled once with static
    ``SeriesLines``.

Each batch of steps is sent with Rerun's columnar ``send_columns``: one call per
entity for the whole batch, instead of one ``log`` per entity and step.

All positions are logged in model coordinates.  Rerun's 2D views draw y
downwards (image convention), so a planar scene gets a static mirror
``Transform3D`` at ``/world`` and is seen with y up, as in the paper.

Timelines: ``step`` (sequence) and ``t`` (model time, one unit of t logged as
one second).  Streams of effects that did not run are absent: without
``contact`` there is no contact set, no mu and no push-out series.  The run's
config (flattened to dotted keys, which Rerun stores with underscores:
``model_gamma``) and version are recording properties, the summary is added as
a property at close; the default blueprint opens on the stem view beside the
plots.  At close the SHA-256 digest of the metrics table (:func:`metrics_digest`)
becomes the property ``digest``: :mod:`pipeline.recording.replay` recomputes it from what
it read and refuses a recording whose numbers do not match it.

Protocol.  The run writes pickled messages to this process's stdin:
``("open", fields)`` (the :class:`StreamWriter` arguments), then
``("steps", (rows, shapes))`` per batch (metrics rows, and
``(step, t, P, chi, mu)`` of the steps whose curve is drawn), then
``("close", summary)``.  The writer answers with one JSON line on stdout,
``{"error": null}`` or the error that stopped it (a full disk): after an error
it keeps reading, so the run never blocks on a writer that gave up.  Input that
ends without ``close`` (the run was killed) still closes the file, with the
summary status ``interrupted``: the steps received so far stay readable.  The
run starts this process with its stop signals blocked (Ctrl-C at a terminal and
a batch system's SIGTERM reach every process of the job): the run stops, then
closes the recording itself.
"""
from __future__ import annotations

import hashlib
import json
import os
import pickle
import sys
import uuid
from typing import BinaryIO, TextIO

import numpy as np
import pyarrow as pa
import rerun as rr
import rerun.blueprint as rrb

from ..tables.metrics import CONTACT_ONLY, INDEX, METRICS, PLOTS

APPLICATION_ID = "stemgrowth"
#: The longest wait of the closing flush for a live viewer (a dead one must not hold the run).
LIVE_FLUSH_SECONDS = 30.0

STEM_COLOR = (46, 160, 67)
CONTACT_COLOR = (220, 50, 47)
STEM_RADIUS = 0.015
#: Line colours of the series of one plot, in the order of ``PLOTS``.
SERIES_COLORS = ((38, 139, 210), (203, 75, 22), (133, 153, 0))

#: The plots in the blueprint's grid, row by row (two columns); a plot not named here comes last.
PLOT_ORDER = ("penetration", "seconds", "omega", "nodes", "mu_mass", "energy", "counts", "k_drift", "length", "tip")


def series_path(name: str) -> str:
    """Entity path of the time series of the metrics column ``name``."""
    return f"/series/{PLOTS[name]}/{name}"


def series_color(name: str) -> tuple[int, int, int]:
    """The colour of a series: distinct among the series sharing its plot."""
    siblings = [other for other, plot in PLOTS.items() if plot == PLOTS[name]]
    return SERIES_COLORS[siblings.index(name) % len(SERIES_COLORS)]


def arc_lengths(P: np.ndarray) -> np.ndarray:
    """Arc length s_i of every node of the polygon P (``stemsolver.geometry.curves.arc_length``, which the
    writer does not import: it would load the solver and its compiled kernels)."""
    return np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(P, axis=0), axis=1))))


def contact_radii(mu: np.ndarray) -> np.ndarray:
    """Point radii for the contact set: area proportional to the mass of mu_k (plus a visible floor)."""
    return 0.02 + 0.1 * np.sqrt(np.maximum(mu, 0.0))


def plots(effects: tuple[str, ...], dim: int) -> list[str]:
    """The plots (``/series/<plot>``) a run with these effects fills, in display order."""
    names = [name for name in PLOTS if "contact" in effects or name not in CONTACT_ONLY]
    if dim == 2:
        names.remove("tip_z")
    filled = dict.fromkeys(PLOTS[name] for name in names)
    return sorted(filled, key=lambda plot: PLOT_ORDER.index(plot) if plot in PLOT_ORDER else len(PLOT_ORDER))


def blueprint(effects: tuple[str, ...], dim: int, bounds: tuple[np.ndarray, np.ndarray] | None = None,
              ranges: dict[str, tuple[float, float]] | None = None) -> rrb.Blueprint:
    """The stem view (with mu below it when contact ran) beside a grid of the time series.

    With ``bounds`` (the model-space box of the stem over the run) the stem view
    opens framed on it (a planar view on that box, a spatial one looking at it), and with ``ranges`` each plot opens on its data's range:
    :meth:`StreamWriter.close` sends that blueprint once the run is known, so the
    viewer (and a screenshot) does not wait for its own fitting.
    """
    view = rrb.Spatial2DView if dim == 2 else rrb.Spatial3DView
    framing = {}
    if bounds is not None and dim == 2:
        lo, hi = bounds
        pad = 0.05 * float(np.max(hi - lo))
        # the view's y axis points down: the y flip of /world maps y to -y
        framing["visual_bounds"] = rrb.VisualBounds2D(x_range=(lo[0] - pad, hi[0] + pad), y_range=(-hi[1] - pad, -lo[1] + pad))
    elif bounds is not None:
        lo, hi = bounds
        centre, size = (lo + hi) / 2, max(float(np.max(hi - lo)), 1e-3)
        # look at the stem from the front, a little from the side and above, z up
        framing["eye_controls"] = rrb.EyeControls3D(position=centre + 1.8 * size * np.array([0.45, -0.8, 0.4]),
                                                    look_target=centre, eye_up=(0.0, 0.0, 1.0))
    # The origin is the root, so that the static transform of /world (the y flip of a
    # planar scene) applies: a view ignores the transform of its own origin.
    left = [view(origin="/", contents="/world/**", name="stem", **framing)]
    if "contact" in effects:
        left.append(rrb.BarChartView(origin="/mu", name="mu along arc length"))
    ranges = ranges or {}
    series = [rrb.TimeSeriesView(origin=f"/series/{plot}", name=plot,
                                 **({"axis_y": rrb.ScalarAxis(range=padded(*ranges[plot]))} if plot in ranges else {}))
              for plot in plots(effects, dim)]
    return rrb.Blueprint(
        rrb.Horizontal(rrb.Vertical(*left, row_shares=[3, 1][:len(left)]), rrb.Grid(*series, grid_columns=2),
                       column_shares=[1, 1]),
        rrb.TimePanel(timeline="step", play_state="following", state="collapsed"), collapse_panels=True)


def padded(lo: float, hi: float) -> tuple[float, float]:
    """The range [lo, hi] with 5% room on both sides (a unit range around a constant)."""
    pad = 0.05 * (hi - lo) if hi > lo else max(abs(lo), 1.0)
    return lo - pad, hi + pad


def nanoseconds(t) -> np.ndarray:
    """Model times t as the integer nanoseconds of the ``t`` timeline (one unit of t is one second)."""
    return np.round(np.asarray(t, dtype=float) * 1e9).astype(np.int64)


def time_columns(steps, t_ns) -> list[rr.TimeColumn]:
    """The ``step`` and ``t`` timelines of a batch of steps."""
    return [rr.TimeColumn("step", sequence=np.asarray(steps, dtype=np.int64)),
            rr.TimeColumn("t", duration=np.asarray(t_ns, dtype=np.int64).astype("timedelta64[ns]"))]


def tensor_column(vectors: list[np.ndarray]) -> rr.components.TensorDataBatch:
    """One 1-D float64 tensor per step, as a single Arrow batch.

    Rerun's Python converter takes one tensor at a time (a Python call each:
    "Tensors do not support batches"); this builds the same Arrow array, the
    struct (shape, names, buffer) with the buffer a dense union whose ``F64``
    member holds the values, for all steps at once.
    """
    kind = rr.components.TensorDataBatch._ARROW_DATATYPE
    shape_field, names_field, buffer_field = kind
    union = buffer_field.type
    n = len(vectors)
    lengths = np.array([len(v) for v in vectors], dtype=np.uint64)
    offsets = np.concatenate(([0], np.cumsum(lengths))).astype(np.int32)
    values = np.concatenate(vectors).astype(np.float64) if n else np.zeros(0)
    members = [field.name for field in union]
    f64 = members.index("F64")
    children = [pa.nulls(0) if field.type == pa.null() else pa.array([], type=field.type) for field in union]
    children[f64] = pa.ListArray.from_arrays(pa.array(offsets), pa.array(values), type=union.field(f64).type)
    buffer = pa.Array.from_buffers(union, n, [None, pa.py_buffer(np.full(n, union.type_codes[f64], dtype=np.int8)),
                                              pa.py_buffer(np.arange(n, dtype=np.int32))], children=children)
    shape = pa.ListArray.from_arrays(pa.array(np.arange(n + 1, dtype=np.int32)), pa.array(lengths),
                                     type=shape_field.type)
    names = pa.nulls(n, type=names_field.type)
    return rr.components.TensorDataBatch(pa.StructArray.from_arrays([shape, names, buffer], fields=list(kind)))


def metrics_digest(table) -> str:
    """SHA-256 of a metrics table as the recording holds it: ``step``, ``t`` in integer
    nanoseconds, then each series as float64 (NaN where a step has no value), column by column.

    ``table`` maps column names to values, in order: a DataFrame or a dict of arrays.
    """
    digest = hashlib.sha256()
    for name in table:
        if name == "step":
            values = np.asarray(table[name], dtype=np.int64)
        elif name == "t":
            values = nanoseconds(table[name])
        else:
            values = np.asarray(table[name], dtype=np.float64)
            values = np.where(np.isnan(values), np.nan, values)  # one bit pattern for every NaN
        digest.update(name.encode() + b"\0" + values.astype(values.dtype.newbyteorder("<")).tobytes())
    return digest.hexdigest()


class StreamWriter:
    """A run's Rerun stream: the file (and a live viewer's gRPC sink), its static part, then batches of steps.

    Parameters
    ----------
    path
        The ``.rrd`` file to write.
    url
        The gRPC URL of a live viewer that receives the stream as well, or None.
    name
        The recording's name (the experiment).
    config
        The run's config as flat dotted keys (recording property ``config``).
    version
        The package version (recording property ``version``).
    dim, effects
        The scene's dimension and the effects that ran; contact streams only with ``contact``.
    obstacles
        ``(entity path, Rerun archetype name, its fields)`` of each obstacle drawing, logged static.
    bounds
        The box ``(lo, hi)`` of the bounded obstacles of a planar scene, or None: the stem view's frame
        grows from it with every curve drawn.
    """

    def __init__(self, path: str, *, url: str | None, name: str, config: dict, version: str, dim: int,
                 effects: tuple[str, ...], obstacles: list[tuple[str, str, dict]],
                 bounds: tuple[np.ndarray, np.ndarray] | None):
        self.dim, self.effects, self.contact = dim, tuple(effects), "contact" in effects
        self.live = url is not None
        self._strips, self._points = (rr.LineStrips2D, rr.Points2D) if dim == 2 else (rr.LineStrips3D, rr.Points3D)
        self.stream = rr.RecordingStream(application_id=APPLICATION_ID, recording_id=str(uuid.uuid4()))
        sinks = [rr.FileSink(str(path))] + ([rr.GrpcSink(url)] if url else [])
        self.stream.set_sinks(*sinks, default_blueprint=blueprint(self.effects, dim))
        self.stream.send_recording_name(name)
        if config:
            self.stream.send_property("config", rr.AnyValues(**config))
        self.stream.send_property("version", rr.AnyValues(version=version))
        if dim == 2:
            self.stream.log("/world", rr.Transform3D(scale=[1.0, -1.0, 1.0]), static=True)
        for entity, archetype, fields in obstacles:
            self.stream.log(entity, getattr(rr, archetype)(**fields), static=True)
        self._style()
        self._rows: list[dict[str, float]] = []  # every step's metrics row (for the ranges and the digest)
        self._lo, self._hi = bounds if bounds is not None else (None, None)
        self._drawn = False

    def _series_names(self) -> list[str]:
        """The metrics columns recorded as series, in the table's order."""
        return [metric.name for metric in METRICS if self.contact or not metric.contact_only]

    def _style(self) -> None:
        """Series styles, colours and stem width, logged once as static: the steps then send only values."""
        for name in self._series_names():
            self.stream.log(series_path(name), rr.SeriesLines(names=name, colors=series_color(name)), static=True)
        self.stream.log("/world/stem", self._strips.from_fields(radii=STEM_RADIUS, colors=STEM_COLOR), static=True)
        if self.contact:
            self.stream.log("/world/contact", self._points.from_fields(colors=CONTACT_COLOR), static=True)
            self.stream.log("/mu", [rr.components.ColorBatch(CONTACT_COLOR).described(rr.BarChart.descriptor_color())],
                            static=True)

    def steps(self, rows: list[dict[str, float]], shapes: list[tuple]) -> None:
        """Send a batch: the series of ``rows``, and the curves, contact sets and mu_k of ``shapes``."""
        self._rows.extend(rows)
        self._send_series(rows)
        if shapes:
            self._send_shapes(shapes)

    def _send_series(self, rows: list[dict[str, float]]) -> None:
        """One ``send_columns`` per series for a batch of rows (a series absent from a row is skipped there)."""
        for name in self._series_names():
            present = [row for row in rows if name in row]
            if present:
                self.stream.send_columns(series_path(name),
                                         indexes=time_columns([r["step"] for r in present], nanoseconds([r["t"] for r in present])),
                                         columns=rr.Scalars.columns(scalars=np.array([r[name] for r in present], dtype=float)))

    def _send_shapes(self, shapes: list[tuple]) -> None:
        """The curves, contact sets and mu_k of a batch of ``(step, t, P, chi, mu)``: one ``send_columns`` per entity.

        mu_k is a bar chart along arc length with bars at the contact nodes only
        (it vanishes elsewhere), between two empty bars at the root and the tip
        that keep the axis on the whole stem; bars one grid step wide.
        """
        steps, times, curves, chis, mus = zip(*shapes)
        curves = [np.asarray(P, dtype=np.float32) for P in curves]
        for P in curves:
            lo, hi = P.min(axis=0), P.max(axis=0)
            self._lo = lo if self._lo is None else np.minimum(self._lo, lo)
            self._hi = hi if self._hi is None else np.maximum(self._hi, hi)
        index = time_columns(steps, nanoseconds(times))
        self.stream.send_columns("/world/stem", indexes=index, columns=self._strips.columns(strips=curves))
        if self.contact:
            self.stream.send_columns("/world/contact", indexes=index, columns=self._points.columns(
                positions=np.concatenate([P[chi] for P, chi in zip(curves, chis)]).reshape(-1, self.dim),
                radii=contact_radii(np.concatenate(mus)).astype(np.float32)).partition([len(chi) for chi in chis]))
            s = [arc_lengths(P) for P in curves]
            at = [np.concatenate(([0.0], si[chi], [si[-1]])) for si, chi in zip(s, chis)]
            masses = [np.concatenate(([0.0], mu, [0.0])) for mu in mus]
            widths = np.array([si[-1] / (len(si) - 1) for si in s], dtype=np.float32)
            self.stream.send_columns("/mu", indexes=index, columns=[
                rr.ComponentColumn(rr.BarChart.descriptor_values(), tensor_column(masses)),
                rr.ComponentColumn(rr.BarChart.descriptor_abscissa(), tensor_column(at)),
                rr.ComponentColumn(rr.BarChart.descriptor_widths(), rr.components.LengthBatch(widths))])
        self._drawn = True

    def metrics(self) -> dict[str, np.ndarray]:
        """The metrics table the recording holds, as columns: ``step``, ``t`` and the recorded series
        (NaN where a step has no value)."""
        rows = self._rows
        table = {"step": np.array([row["step"] for row in rows], dtype=np.int64),
                 "t": np.array([row["t"] for row in rows], dtype=float)}
        for name in self._series_names():
            if any(name in row for row in rows):
                table[name] = np.array([row.get(name, np.nan) for row in rows], dtype=float)
        return table

    @staticmethod
    def _ranges(table: dict[str, np.ndarray]) -> dict[str, tuple[float, float]]:
        """The range of each plot's finite values."""
        ranges = {}
        for name in [name for name in table if name not in INDEX]:
            finite = table[name][np.isfinite(table[name])]
            if finite.size:
                lo, hi = ranges.get(PLOTS[name], (np.inf, -np.inf))
                ranges[PLOTS[name]] = (min(lo, float(finite.min())), max(hi, float(finite.max())))
        return ranges

    def close(self, summary: dict) -> None:
        """The framed blueprint, the ``summary`` property (status, message, steps, t_end, effects) and the
        digest of the metrics; then flush and finish the file (it gets its footer: ``rerun rrd verify`` passes).

        With a live viewer the flush waits at most ``LIVE_FLUSH_SECONDS``: a viewer that went away
        mid-run makes it raise (the file is complete all the same), never wait for ever with the
        run's stop signals held."""
        table = self.metrics()
        if self._drawn:
            self.stream.send_blueprint(blueprint(self.effects, self.dim, (self._lo, self._hi), self._ranges(table)))
        self.stream.send_property("summary", rr.AnyValues(**summary))
        self.stream.send_property("digest", rr.AnyValues(metrics_sha256=metrics_digest(table)))
        try:
            self.stream.flush(timeout_sec=LIVE_FLUSH_SECONDS if self.live else 1e38)
        finally:  # the file gets its footer even when the live sink failed
            self.stream.disconnect()

    def lost(self) -> dict:
        """The summary of a run whose process ended without closing the recording (killed)."""
        last = self._rows[-1] if self._rows else {"step": 0, "t": float("nan")}
        return {"status": "interrupted", "message": "the run's process ended before it closed the recording",
                "steps": int(last["step"]), "t_end": float(last["t"]), "effects": ", ".join(self.effects)}


def _error(error: Exception) -> str:
    return f"{type(error).__name__}: {error}"


def serve(messages: BinaryIO, replies: TextIO) -> None:
    """Write the recording the ``messages`` describe (see the module docstring); answer on ``replies``."""
    writer, error, summary = None, None, None
    while summary is None:
        try:
            kind, body = pickle.load(messages)
        except (EOFError, pickle.UnpicklingError):  # the run's process is gone
            break
        if kind == "close":
            summary = body
        elif error is None:  # after an error: read on, write nothing
            try:
                if kind == "open":
                    writer = StreamWriter(**body)
                else:
                    writer.steps(*body)
            except Exception as failure:  # whatever Rerun or the file system raises
                error = _error(failure)
    if writer is not None and error is None:
        try:
            writer.close(summary if summary is not None else writer.lost())
        except Exception as failure:  # a full disk shows here: the file writer stopped
            error = _error(failure)
    try:
        replies.write(json.dumps({"error": error}) + "\n")
        replies.flush()
    except OSError:  # nobody is listening any more
        pass


def main() -> None:
    """Serve stdin; the answer goes to the original stdout, and anything else printed to stderr.

    Once the file is finished and the answer sent, the process ends at once: the
    interpreter's own teardown of Rerun would keep the run waiting for it.
    """
    replies = os.fdopen(os.dup(sys.stdout.fileno()), "w")
    os.dup2(sys.stderr.fileno(), sys.stdout.fileno())
    serve(sys.stdin.buffer, replies)
    sys.stderr.flush()
    os._exit(0)


if __name__ == "__main__":
    main()
