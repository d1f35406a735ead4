"""A run's Rerun stream: the file ``recording.rrd`` (and a live viewer), written from the run's process.

:class:`StreamWriter` owns the ``RecordingStream``; :class:`pipeline.recording.recording.RunRecording`
feeds it batches of steps.  Rerun encodes and writes from its own native
threads, so what the run's thread pays per batch is the conversion of the
numbers into Arrow columns and one ``send_columns`` call per entity.

Layout of the recording (entity paths), for a planar (2D) or spatial (3D) scene:

``/world/obstacles/<i>``
    The obstacles Omega, logged once as static, each as its shape draws itself
    (:meth:`stemsolver.shapes.base.Obstacle.drawing`; a union part by part at
    ``<i>/<j>``): discs (balls) as ellipses (ellipsoids), boxes as boxes,
    capsules as an outline (a capsule), a half-plane (half-space) as a stretch
    of its boundary line (a large quad), a polygon as its closed outline.
``/world/stem``
    The grown part P(t, [0, t]) as a line strip.
``/world/contact``
    The contact set chi(t) (nodes touching Omega after the push-out (pig)) as
    points on the curve, of area proportional to their mass of mu_k.
``/world/scale``
    A scale bar: a segment of a round length, labelled with it, below the stem.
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
``/description``
    A markdown ``TextDocument``: the experiment, its parameters, the run's
    status and outcome (:mod:`pipeline.recording.blueprint` lays the views out).

Each batch of steps is sent with Rerun's columnar ``send_columns``: one call per
entity for the whole batch, instead of one ``log`` per entity and step.

All positions are logged in model coordinates.  Rerun's 2D views draw y
downwards (image convention), so a planar scene gets a static mirror
``Transform3D`` at ``/world`` and is seen with y up, as in the paper.

Timelines: ``step`` (sequence) and ``t`` (model time, one unit of t logged as
one second).  Streams of effects that did not run are absent: without
``contact`` there is no contact set, no mu and no push-out series.  The run's
config (flattened to dotted keys, which Rerun stores with underscores:
``model_gamma``) and version are recording properties, and so is the summary.

After every batch the recording gets the SHA-256 digest of the metrics table
sent so far (:class:`MetricsDigest`, property ``digest``, with the number of
rows it covers) and a provisional summary (status ``interrupted``): a run killed
outright leaves a file whose steps up to its last batch are readable and
verified (:mod:`pipeline.recording.replay` recomputes the digest from what it read
and refuses a recording whose numbers do not match it).  At close the summary
and the digest of the whole table replace them, and the file gets its footer.
"""
from __future__ import annotations

import hashlib
import threading
import uuid

import numpy as np
import pyarrow as pa
import rerun as rr

from stemsolver.geometry.curves import arc_length
from stemsolver.run.records import joined

from ..tables.metrics import INDEX, METRICS, PLOTS
from .blueprint import STEM_COLOR, blueprint, scale_length

APPLICATION_ID = "stemgrowth"
#: The longest wait of the closing flush for a live viewer (a dead one must not hold the run).
LIVE_FLUSH_SECONDS = 30.0
#: The longest wait of the closing flush for the file (a disk that hangs must not hold the run).
FILE_FLUSH_SECONDS = 30.0
#: The longest wait for Rerun to finish the file (its footer) after the flush.  Rerun's file sink can wait
#: for ever there once its writer thread has stopped on a failed write (a full disk, seen at load).
DISCONNECT_SECONDS = 15.0

CONTACT_COLOR = (220, 50, 47)
SCALE_COLOR = (200, 200, 200)
STEM_RADIUS = 0.015
#: Line colours of the series of one plot, in the order of ``PLOTS``.
SERIES_COLORS = ((38, 139, 210), (203, 75, 22), (133, 153, 0))


class LiveViewerLost(Exception):
    """The live viewer went away before the closing flush reached it (the file is complete)."""


def series_path(name: str) -> str:
    """Entity path of the time series of the metrics column ``name``."""
    return f"/series/{PLOTS[name]}/{name}"


def series_color(name: str) -> tuple[int, int, int]:
    """The colour of a series: distinct among the series sharing its plot."""
    siblings = [other for other, plot in PLOTS.items() if plot == PLOTS[name]]
    return SERIES_COLORS[siblings.index(name) % len(SERIES_COLORS)]


def contact_radii(mu: np.ndarray) -> np.ndarray:
    """Point radii for the contact set: area proportional to the mass of mu_k (plus a visible floor)."""
    return 0.02 + 0.1 * np.sqrt(np.maximum(mu, 0.0))


def nanoseconds(t) -> np.ndarray:
    """Model times t as the integer nanoseconds of the ``t`` timeline (one unit of t is one second)."""
    return np.round(np.asarray(t, dtype=float) * 1e9).astype(np.int64)


def time_columns(steps, t_ns) -> list[rr.TimeColumn]:
    """The ``step`` and ``t`` timelines of a batch of steps."""
    return [rr.TimeColumn("step", sequence=np.asarray(steps, dtype=np.int64)),
            rr.TimeColumn("t", duration=np.asarray(t_ns, dtype=np.int64).astype("timedelta64[ns]"))]


#: The Arrow type of Rerun's ``TensorData`` component, as its own converter makes it.
TENSOR_TYPE = rr.components.TensorDataBatch(np.zeros(1)).as_arrow_array().type


def tensor_column(vectors: list[np.ndarray]) -> rr.components.TensorDataBatch:
    """One 1-D float64 tensor per step, as a single Arrow batch.

    Rerun's Python converter takes one tensor at a time (a Python call each:
    "Tensors do not support batches"); this builds the same Arrow array, of the
    type Rerun's converter gives (:data:`TENSOR_TYPE`): the struct (shape, names,
    buffer) with the buffer a dense union whose ``F64`` member holds the values,
    for all steps at once.
    """
    shape_field, names_field, buffer_field = TENSOR_TYPE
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
    return rr.components.TensorDataBatch(pa.StructArray.from_arrays([shape, names, buffer], fields=list(TENSOR_TYPE)))


def _column_bytes(name: str, values) -> bytes:
    """The bytes of a metrics column as the digest reads them: ``step`` as int64, ``t`` in integer
    nanoseconds, a series as float64 with one bit pattern for every NaN; little-endian."""
    if name == "step":
        values = np.asarray(values, dtype=np.int64)
    elif name == "t":
        values = nanoseconds(values)
    else:
        values = np.asarray(values, dtype=np.float64)
        values = np.where(np.isnan(values), np.nan, values)
    return values.astype(values.dtype.newbyteorder("<")).tobytes()


class MetricsDigest:
    """SHA-256 of a metrics table as the recording holds it, fed row batch by row batch.

    Each column (``step``, ``t`` and the series, NaN where a row has no value)
    has a SHA-256 of its bytes (:func:`_column_bytes`); the digest is the SHA-256
    of the columns' names and digests in the order of ``order``.  Fed the whole
    table at once or in batches, it is the same.
    """

    def __init__(self, order: list[str]):
        self.order = list(order)
        self.rows = 0
        self._columns: dict[str, "hashlib._Hash"] = {}

    def update(self, table) -> None:
        """Add the rows of ``table`` (column name -> values, every column of the same length)."""
        n = len(next(iter(table.values()))) if len(table) else 0
        for name, values in table.items():
            if name not in self._columns:  # a series that starts later: NaN on the rows before
                self._columns[name] = hashlib.sha256(_column_bytes(name, np.full(self.rows, np.nan)))
            self._columns[name].update(_column_bytes(name, values))
        for name in set(self._columns) - set(table):
            self._columns[name].update(_column_bytes(name, np.full(n, np.nan)))
        self.rows += n

    def hexdigest(self) -> str:
        digest = hashlib.sha256()
        for name in sorted(self._columns, key=self.order.index):
            digest.update(name.encode() + b"\0" + self._columns[name].digest())
        return digest.hexdigest()


def metrics_digest(table) -> str:
    """The :class:`MetricsDigest` of a whole metrics table (a DataFrame or a dict of arrays)."""
    digest = MetricsDigest([*INDEX, *(metric.name for metric in METRICS)])
    digest.update({name: np.asarray(table[name]) for name in table})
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
    description
        The markdown of ``/description`` before the run (its end is added at close).
    bare
        Lay the viewer out without its top panel (:func:`pipeline.recording.blueprint.blueprint`).
    """

    def __init__(self, path: str, *, url: str | None, name: str, config: dict, version: str, dim: int,
                 effects: tuple[str, ...], obstacles: list[tuple[str, str, dict]],
                 bounds: tuple[np.ndarray, np.ndarray] | None, description: str = "", bare: bool = False):
        self.dim, self.effects, self.contact, self.bare = dim, tuple(effects), "contact" in effects, bare
        self.url = url
        self._strips, self._points = (rr.LineStrips2D, rr.Points2D) if dim == 2 else (rr.LineStrips3D, rr.Points3D)
        self.stream = rr.RecordingStream(application_id=APPLICATION_ID, recording_id=str(uuid.uuid4()))
        sinks = [rr.FileSink(str(path))] + ([rr.GrpcSink(url)] if url else [])
        self.stream.set_sinks(*sinks, default_blueprint=blueprint(self.effects, dim, bare=bare))
        self.stream.send_recording_name(name)
        if config:
            self.stream.send_property("config", rr.AnyValues(**config))
        self.stream.send_property("version", rr.AnyValues(version=version))
        if dim == 2:
            self.stream.log("/world", rr.Transform3D(scale=[1.0, -1.0, 1.0]), static=True)
        for entity, archetype, fields in obstacles:
            self.stream.log(entity, getattr(rr, archetype)(**fields), static=True)
        self._style()
        self._description = description
        self.stream.log("/description", rr.TextDocument(description, media_type=rr.MediaType.MARKDOWN), static=True)
        self.digest = MetricsDigest([*INDEX, *self._series_names()])
        self._last: dict | None = None  # the last row sent
        self._ranges: dict[str, tuple[float, float]] = {}
        self._lo, self._hi = bounds if bounds is not None else (None, None)
        if bounds is not None:
            self._scale()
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

    def _scale(self) -> None:
        """The scale bar below the box of the stem and the obstacles, logged static (replaced as the box grows)."""
        lo, hi = np.asarray(self._lo, dtype=float), np.asarray(self._hi, dtype=float)
        length = scale_length(lo, hi)
        start = lo.copy()
        start[1] -= 0.1 * float(np.max(hi - lo)) if self.dim == 2 else 0.0
        bar = np.stack((start, start + np.eye(self.dim)[0] * length))
        self.stream.log("/world/scale", self._strips([bar], colors=SCALE_COLOR, radii=STEM_RADIUS / 2,
                                                     labels=[f"{length:g}"], show_labels=True), static=True)

    def steps(self, parts: list[dict[str, np.ndarray]], shapes: list[tuple]) -> None:
        """Send a batch: the series of ``parts`` (the metrics columns of consecutive blocks of steps,
        :meth:`stemsolver.run.records.StepBlock.columns`), and the curves, contact sets and mu_k of
        ``shapes``; then the digest of every row sent so far and a provisional summary (what a killed run
        leaves), and start writing them to the file (a run killed outright keeps the batches written before
        its last)."""
        if shapes:
            self._send_shapes(shapes)
        if parts:
            table = self._send_series(parts)
            self.digest.update(table)
            self._last = {"step": table["step"][-1], "t": table["t"][-1]}
            self.stream.send_property("digest", rr.AnyValues(metrics_sha256=self.digest.hexdigest(),
                                                             rows=self.digest.rows))
            self.stream.send_property("summary", rr.AnyValues(**self.lost()))
            self.stream.flush(timeout_sec=0)  # started, not waited for: on disk by the next batch, if killed

    def _send_series(self, parts: list[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
        """One ``send_columns`` per series for a batch of blocks' columns (a series absent from a block is
        skipped there); returns the batch as columns (``step``, ``t``, the series present, NaN where a block
        lacks one)."""
        joint = joined(parts)
        table = {"step": joint["step"].astype(np.int64), "t": joint["t"].astype(float)}
        sizes = [len(part["step"]) for part in parts]
        for name in self._series_names():
            if name not in joint:
                continue
            values = table[name] = joint[name].astype(float)
            at = np.flatnonzero(np.repeat([name in part for part in parts], sizes))
            self.stream.send_columns(series_path(name), indexes=time_columns(table["step"][at], nanoseconds(table["t"][at])),
                                     columns=rr.Scalars.columns(scalars=values[at]))
            finite = values[np.isfinite(values)]
            if finite.size:
                lo, hi = self._ranges.get(PLOTS[name], (np.inf, -np.inf))
                self._ranges[PLOTS[name]] = (min(lo, float(finite.min())), max(hi, float(finite.max())))
        return table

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
            s = [arc_length(P) for P in curves]
            at = [np.concatenate(([0.0], si[chi], [si[-1]])) for si, chi in zip(s, chis)]
            masses = [np.concatenate(([0.0], mu, [0.0])) for mu in mus]
            widths = np.array([si[-1] / (len(si) - 1) for si in s], dtype=np.float32)
            self.stream.send_columns("/mu", indexes=index, columns=[
                rr.ComponentColumn(rr.BarChart.descriptor_values(), tensor_column(masses)),
                rr.ComponentColumn(rr.BarChart.descriptor_abscissa(), tensor_column(at)),
                rr.ComponentColumn(rr.BarChart.descriptor_widths(), rr.components.LengthBatch(widths))])
        self._drawn = True

    def close(self, summary: dict, outcome: str = "") -> None:
        """The framed blueprint with its scale bar, the description's end (``outcome``, markdown), the
        ``summary`` property (status, message, steps, t_end, effects) and the digest of the metrics; then
        flush and finish the file (it gets its footer: ``rerun rrd verify`` passes).

        Every wait is bounded: the flush waits at most ``FILE_FLUSH_SECONDS``, or with a live
        viewer ``LIVE_FLUSH_SECONDS``, and finishing the file ``DISCONNECT_SECONDS``.  Raises
        ``RuntimeError`` when the file could not be written (Rerun's file writer stopped: a full disk),
        :class:`LiveViewerLost` when only the live viewer went away (the file is complete)."""
        if self._drawn:
            self._scale()
            self.stream.send_blueprint(blueprint(self.effects, self.dim, (self._lo, self._hi), self._ranges,
                                                 bare=self.bare))
        if outcome:
            self.stream.log("/description", rr.TextDocument(self._description + outcome,
                                                            media_type=rr.MediaType.MARKDOWN), static=True)
        self.stream.send_property("summary", rr.AnyValues(**summary))
        self.stream.send_property("digest", rr.AnyValues(metrics_sha256=self.digest.hexdigest(), rows=self.digest.rows))
        lost = None
        try:
            self.stream.flush(timeout_sec=LIVE_FLUSH_SECONDS if self.url else FILE_FLUSH_SECONDS)
        except RuntimeError as error:
            lost = error
        finished = self._disconnect()  # the file gets its footer even when the live sink failed
        if lost is not None and (self.url is None or "file" in str(lost).lower()):
            raise lost
        if not finished:
            raise RuntimeError(f"Rerun's file writer did not finish the file within {DISCONNECT_SECONDS:g} s "
                               "(a failed write); the file keeps what it had written")
        if lost is not None:
            raise LiveViewerLost(f"the live viewer at {self.url} went away: {lost}")

    def _disconnect(self) -> bool:
        """Finish the file (Rerun's ``disconnect``), waiting at most :data:`DISCONNECT_SECONDS`; False when it
        has not finished by then.  The wait is left to a daemon thread, and Rerun's exit handler, which would
        wait for the same writer, is taken off: the process still ends."""
        finishing = threading.Thread(target=self.stream.disconnect, name="rerun-disconnect", daemon=True)
        finishing.start()
        finishing.join(DISCONNECT_SECONDS)
        if finishing.is_alive():
            rr.unregister_shutdown()
            return False
        return True

    def lost(self) -> dict:
        """The summary of a run whose process ended without closing the recording (killed)."""
        last = self._last or {"step": 0, "t": float("nan")}
        return {"status": "interrupted", "message": "the run's process ended before it closed the recording",
                "steps": int(last["step"]), "t_end": float(last["t"]), "effects": ", ".join(self.effects)}
