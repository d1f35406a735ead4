"""Stream a run into a Rerun recording (``recording.rrd``).

Layout of the recording (entity paths), for a planar (2D) or spatial (3D) scene:

``/world/obstacles/<i>``
    The obstacles Omega, logged once as static: discs (balls) as ellipses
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
    phase; declared in :mod:`pipeline.metrics`), styled once with static
    ``SeriesLines``.

Everything that changes per step is buffered and sent with Rerun's columnar
``send_columns`` every ``BATCH`` steps and at :meth:`RunRecording.close`: one
call per entity for a whole batch of steps, instead of one ``log`` per entity
and step (a few microseconds per logged step instead of about a millisecond).

All positions are logged in model coordinates.  Rerun's 2D views draw y
downwards (image convention), so a planar scene gets a static mirror
``Transform3D`` at ``/world`` and is seen with y up, as in the paper.

Timelines: ``step`` (sequence) and ``t`` (model time, one unit of t logged as
one second).  Streams of effects that did not run are absent: without
``contact`` there is no contact set, no mu and no push-out series.  The run's
config (flattened to dotted keys by :func:`pipeline.summary.flatten`, which
Rerun stores with underscores: ``model_gamma``) and version are recording
properties, the summary is added as a property by :meth:`RunRecording.close`;
the default blueprint opens on the stem view beside the plots.  At close the
SHA-256 digest of the metrics table (:func:`metrics_digest`) becomes the
property ``digest``: :mod:`pipeline.replay` recomputes it from what it read and
refuses a recording whose numbers do not match it.

Sinks: the file always; with ``live`` also a viewer (:mod:`pipeline.viewer`),
which receives the same stream while the run goes.

Levels: ``full`` logs the series every step and the curve, contact set and mu
every ``every``-th step (and always at the last step); ``series`` logs the
series every step and the curve only at the last step.
"""
from __future__ import annotations

import hashlib
import uuid
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import rerun as rr
import rerun.blueprint as rrb

from stemsolver import Box, Capsule, ConfigError, Disc, HalfPlane, RunSummary, Scene, StepRecord, Union
from stemsolver.curves import arc_length

from .metrics import CONTACT_ONLY, INDEX, METRICS, PLOTS
from .summary import flatten

APPLICATION_ID = "stemgrowth"
LEVELS = ("full", "series")

STEM_COLOR = (46, 160, 67)
OBSTACLE_COLOR = (140, 110, 80)
CONTACT_COLOR = (220, 50, 47)
STEM_RADIUS = 0.015
#: Line colours of the series of one plot, in the order of ``PLOTS``.
SERIES_COLORS = ((38, 139, 210), (203, 75, 22), (133, 153, 0))

#: The plots in the blueprint's grid, row by row (two columns); a plot not named here comes last.
PLOT_ORDER = ("penetration", "seconds", "omega", "nodes", "mu_mass", "energy", "counts", "k_drift", "length", "tip")
#: Steps buffered before they are sent as columns (a run killed without ``close`` loses at most these).
BATCH = 100


def series_path(name: str) -> str:
    """Entity path of the time series of the metrics column ``name``."""
    return f"/series/{PLOTS[name]}/{name}"


def series_color(name: str) -> tuple[int, int, int]:
    """The colour of a series: distinct among the series sharing its plot."""
    siblings = [other for other, plot in PLOTS.items() if plot == PLOTS[name]]
    return SERIES_COLORS[siblings.index(name) % len(SERIES_COLORS)]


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


def obstacle_archetype(obstacle, extent: float):
    """The Rerun archetype drawing one (non-union) obstacle of dimension 2 or 3."""
    dim, color = obstacle.dim, OBSTACLE_COLOR
    if isinstance(obstacle, Disc):
        half = [[obstacle.radius] * dim]
        if dim == 2:
            return rr.Ellipses2D(centers=[obstacle.center], half_sizes=half, colors=color)
        return rr.Ellipsoids3D(centers=[obstacle.center], half_sizes=half, colors=color, fill_mode="solid")
    if isinstance(obstacle, Box):
        if dim == 2:
            return rr.Boxes2D(centers=[obstacle.center], half_sizes=[obstacle.half_size], colors=color)
        return rr.Boxes3D(centers=[obstacle.center], half_sizes=[obstacle.half_size], colors=color, fill_mode="solid")
    if isinstance(obstacle, Capsule):
        a, b = np.asarray(obstacle.a, dtype=float), np.asarray(obstacle.b, dtype=float)
        if dim == 2:
            return rr.LineStrips2D([_capsule_outline(a, b, obstacle.radius)], colors=color)
        length = float(np.linalg.norm(b - a))
        return rr.Capsules3D(lengths=[length], radii=[obstacle.radius], translations=[a],
                             quaternions=[_quaternion_from_z((b - a) / length)], colors=color, fill_mode="solid")
    if isinstance(obstacle, HalfPlane):
        p = np.asarray(obstacle.point, dtype=float)
        n = np.asarray(obstacle.normal, dtype=float) / np.linalg.norm(obstacle.normal)
        if dim == 2:
            tangent = np.array([-n[1], n[0]])
            return rr.LineStrips2D([[p - extent * tangent, p + extent * tangent]], colors=color)
        e1 = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(n, e1)
        quad = p + extent * np.array([e1 + e2, e1 - e2, -e1 - e2, -e1 + e2])
        return rr.Mesh3D(vertex_positions=quad, triangle_indices=[[0, 1, 2], [0, 2, 3]], albedo_factor=color)
    raise TypeError(f"no drawing for obstacle {type(obstacle).__name__}")


def _obstacle_entities(obstacle, path: str, extent: float):
    """(entity path, archetype) pairs of an obstacle; a union is drawn part by part."""
    if isinstance(obstacle, Union):
        for j, part in enumerate(obstacle.parts):
            yield from _obstacle_entities(part, f"{path}/{j}", extent)
    else:
        yield path, obstacle_archetype(obstacle, extent)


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
    :meth:`RunRecording.close` sends that blueprint once the run is known, so the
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

    Rerun's Python converter takes one tensor at a time (about 0.2 ms each:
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


def metrics_digest(table: pd.DataFrame) -> str:
    """SHA-256 of a metrics table as the recording holds it: ``step``, ``t`` in integer
    nanoseconds, then each series as float64 (NaN where a step has no value), column by column."""
    digest = hashlib.sha256()
    for name in table.columns:
        if name == "step":
            values = table[name].to_numpy(dtype=np.int64)
        elif name == "t":
            values = nanoseconds(table[name])
        else:
            values = table[name].to_numpy(dtype=np.float64)
            values = np.where(np.isnan(values), np.nan, values)  # one bit pattern for every NaN
        digest.update(name.encode() + b"\0" + values.astype(values.dtype.newbyteorder("<")).tobytes())
    return digest.hexdigest()


class RunRecording:
    """A run's Rerun recording, written to ``path`` as the solver streams its steps.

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
        With ``full``, log the curve, contact set and mu every ``every``-th step.
    viewer
        A live viewer (:class:`pipeline.viewer.LiveViewer`) that receives the stream as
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
        self.effects, self.dim = tuple(effects), scene.dim
        self.contact = "contact" in self.effects
        self._strips, self._points = (rr.LineStrips2D, rr.Points2D) if self.dim == 2 else (rr.LineStrips3D, rr.Points3D)
        self.stream = rr.RecordingStream(application_id=APPLICATION_ID, recording_id=str(uuid.uuid4()))
        sinks = [rr.FileSink(str(self.path))] + ([rr.GrpcSink(viewer.url)] if viewer is not None else [])
        self.stream.set_sinks(*sinks, default_blueprint=blueprint(self.effects, self.dim))
        self.stream.send_recording_name(str(config.get("experiment", self.path.stem)))
        if config:
            self.stream.send_property("config", rr.AnyValues(**flatten(config)))
        self.stream.send_property("version", rr.AnyValues(version=version))
        if self.dim == 2:
            self.stream.log("/world", rr.Transform3D(scale=[1.0, -1.0, 1.0]), static=True)
        extent = _half_plane_extent(scene)
        for i, obstacle in enumerate(scene.obstacles):
            for entity, archetype in _obstacle_entities(obstacle, f"/world/obstacles/{i}", extent):
                self.stream.log(entity, archetype, static=True)
        self._style()
        self._rows: list[dict[str, float]] = []    # every step's metrics row (for the ranges and the digest)
        self._sent = 0                             # rows already sent
        self._shapes: list[StepRecord] = []        # steps whose curve waits to be sent
        self._last: StepRecord | None = None
        self._last_drawn = -1
        self._closed = False
        # a planar view is framed on the stem and the bounded obstacles (Simulation 2: both discs)
        boxes = [np.stack(o.bounds()) for o in scene.obstacles if self.dim == 2 and np.all(np.isfinite(o.bounds()))]
        self._lo = np.min([b[0] for b in boxes], axis=0) if boxes else None
        self._hi = np.max([b[1] for b in boxes], axis=0) if boxes else None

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

    def _send_series(self, rows: list[dict[str, float]]) -> None:
        """One ``send_columns`` per series for a batch of rows (a series absent from a row is skipped there)."""
        for name in self._series_names():
            present = [row for row in rows if name in row]
            if present:
                self.stream.send_columns(series_path(name),
                                         indexes=time_columns([r["step"] for r in present], nanoseconds([r["t"] for r in present])),
                                         columns=rr.Scalars.columns(scalars=np.array([r[name] for r in present], dtype=float)))

    def _send_shapes(self, records: list[StepRecord]) -> None:
        """The curves, contact sets and mu_k of a batch of steps: one ``send_columns`` per entity.

        mu_k is a bar chart along arc length with bars at the contact nodes only
        (it vanishes elsewhere), between two empty bars at the root and the tip
        that keep the axis on the whole stem; bars one grid step wide.
        """
        curves = [record.P.astype(np.float32) for record in records]
        for P in curves:
            lo, hi = P.min(axis=0), P.max(axis=0)
            self._lo = lo if self._lo is None else np.minimum(self._lo, lo)
            self._hi = hi if self._hi is None else np.maximum(self._hi, hi)
        index = time_columns([r.step for r in records], nanoseconds([r.t for r in records]))
        self.stream.send_columns("/world/stem", indexes=index, columns=self._strips.columns(strips=curves))
        if self.contact:
            counts = [len(record.chi) for record in records]
            self.stream.send_columns("/world/contact", indexes=index, columns=self._points.columns(
                positions=np.concatenate([P[r.chi] for P, r in zip(curves, records)]).reshape(-1, self.dim),
                radii=contact_radii(np.concatenate([r.mu for r in records])).astype(np.float32)).partition(counts))
            s = [arc_length(P) for P in curves]
            at = [np.concatenate(([0.0], si[r.chi], [si[-1]])) for si, r in zip(s, records)]
            masses = [np.concatenate(([0.0], r.mu, [0.0])) for r in records]
            widths = np.array([si[-1] / (len(si) - 1) for si in s], dtype=np.float32)
            self.stream.send_columns("/mu", indexes=index, columns=[
                rr.ComponentColumn(rr.BarChart.descriptor_values(), tensor_column(masses)),
                rr.ComponentColumn(rr.BarChart.descriptor_abscissa(), tensor_column(at)),
                rr.ComponentColumn(rr.BarChart.descriptor_widths(), rr.components.LengthBatch(widths))])
        self._last_drawn = records[-1].step

    def _flush(self) -> None:
        """Send what the buffers hold."""
        self._send_series(self._rows[self._sent:])
        self._sent = len(self._rows)
        if self._shapes:
            self._send_shapes(self._shapes)
            self._shapes = []

    def log_step(self, record: StepRecord) -> None:
        """Buffer one step: its series always, its curve when the level and ``every`` ask for it."""
        if self._closed:
            raise RuntimeError(f"{self.path} is closed")
        self._rows.append(record.scalars())
        if self.level == "full" and record.step % self.every == 0:
            self._shapes.append(record)
        self._last = record
        if len(self._rows) - self._sent >= BATCH:
            self._flush()

    def metrics(self) -> pd.DataFrame:
        """The metrics table the recording holds: ``step``, ``t`` and the recorded series."""
        names = [name for name in self._series_names() if any(name in row for row in self._rows)]
        return pd.DataFrame(self._rows, columns=[*INDEX, *names])

    def _ranges(self, table: pd.DataFrame) -> dict[str, tuple[float, float]]:
        """The range of each plot's finite values."""
        ranges = {}
        for name in table.columns.drop(list(INDEX)):
            finite = table[name].to_numpy(dtype=float)
            finite = finite[np.isfinite(finite)]
            if finite.size:
                lo, hi = ranges.get(PLOTS[name], (np.inf, -np.inf))
                ranges[PLOTS[name]] = (min(lo, float(finite.min())), max(hi, float(finite.max())))
        return ranges

    def close(self, summary: RunSummary) -> None:
        """Send what is buffered, the last step's curve if it was skipped, the summary and the
        digest of the metrics, then flush and finish the file.

        Idempotent: later calls do nothing.  After it the file has its footer
        (``rerun rrd verify`` passes) and can be read back.
        """
        if self._closed:
            return
        if self._last is not None and self._last_drawn != self._last.step and \
                (not self._shapes or self._shapes[-1] is not self._last):
            self._shapes.append(self._last)
        self._flush()
        table = self.metrics()
        if self._last_drawn >= 0:
            self.stream.send_blueprint(blueprint(self.effects, self.dim, (self._lo, self._hi), self._ranges(table)))
        self.stream.send_property("summary", rr.AnyValues(
            status=summary.status, message=summary.message, steps=summary.steps, t_end=summary.t_end,
            effects=", ".join(summary.effects)))
        self.stream.send_property("digest", rr.AnyValues(metrics_sha256=metrics_digest(table)))
        self.stream.flush()
        self.stream.disconnect()
        self._closed = True

    def linger(self) -> None:
        """Keep a served viewer up until Ctrl-C (:meth:`pipeline.viewer.LiveViewer.linger`); else return."""
        if self.viewer is not None:
            self.viewer.linger()
