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
    phase), styled once with static ``SeriesLines``; buffered and sent as
    columns every ``SERIES_BATCH`` steps and at :meth:`RunRecording.close`.

All positions are logged in model coordinates.  Rerun's 2D views draw y
downwards (image convention), so a planar scene gets a static mirror
``Transform3D`` at ``/world`` and is seen with y up, as in the paper.

Timelines: ``step`` (sequence) and ``t`` (model time, one unit of t logged as
one second).  Streams of effects that did not run are absent: without
``contact`` there is no contact set, no mu and no push-out series.  The run's
config (flattened to dotted keys by :func:`pipeline.summary.flatten`, which
Rerun stores with underscores: ``model_gamma``) and version are recording
properties, the summary is added as a property by :meth:`RunRecording.close`;
the default blueprint opens on the stem view beside the plots.

Levels: ``full`` logs the series every step and the curve, contact set and mu
every ``every``-th step (and always at the last step); ``series`` logs the
series every step and the curve only at the last step.
"""
from __future__ import annotations

import uuid
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from stemsolver import Box, Capsule, ConfigError, Disc, HalfPlane, RunSummary, Scene, StepRecord, Union

from .summary import flatten

APPLICATION_ID = "stemgrowth"
LEVELS = ("full", "series")

STEM_COLOR = (46, 160, 67)
OBSTACLE_COLOR = (140, 110, 80)
CONTACT_COLOR = (220, 50, 47)
STEM_RADIUS = 0.015
#: Line colours of the series of one plot, in the order of ``PLOTS``.
SERIES_COLORS = ((38, 139, 210), (203, 75, 22), (133, 153, 0))

#: Which plot each column of ``StepRecord.scalars()`` goes to, in the table's order (other columns get a
#: plot of their own).
PLOTS = {
    "nodes": "nodes",
    "E_before": "penetration", "E_after": "penetration",
    "omega_L2": "omega", "omega_Linf": "omega",
    "mu_mass": "mu_mass", "energy": "energy",
    "pushout_iterations": "counts", "contacts": "counts",
    "k_drift": "k_drift", "length": "length",
    "tip_x": "tip", "tip_y": "tip", "tip_z": "tip",
    "seconds_regular": "seconds", "seconds_pushout": "seconds",
}
#: The plots in the blueprint's grid, row by row (two columns; the viewer's notices cover the top right).
PLOT_ORDER = ("penetration", "seconds", "omega", "nodes", "mu_mass", "energy", "counts", "k_drift", "length", "tip")
#: Columns that only exist when the push-out ran.
CONTACT_SERIES = frozenset({"E_before", "E_after", "omega_L2", "omega_Linf", "mu_mass", "energy",
                            "pushout_iterations", "contacts", "seconds_pushout"})
#: Columns that are the timelines, not series.
INDEX = ("step", "t")
#: Steps of series buffered before they are sent as columns (a run killed without ``close`` loses at most these).
SERIES_BATCH = 100


def series_path(name: str) -> str:
    """Entity path of the time series of the metrics column ``name``."""
    return f"/series/{PLOTS.get(name, name)}/{name}"


def series_color(name: str) -> tuple[int, int, int]:
    """The colour of a series: distinct among the series sharing its plot."""
    siblings = [other for other, plot in PLOTS.items() if plot == PLOTS.get(name, name)]
    return SERIES_COLORS[siblings.index(name) % len(SERIES_COLORS) if name in siblings else 0]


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


def arc_lengths(P: np.ndarray) -> np.ndarray:
    """Arc length s_i of every node of the polygon P."""
    return np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(P, axis=0), axis=1))))


def contact_radii(mu: np.ndarray) -> np.ndarray:
    """Point radii for the contact set: area proportional to the mass of mu_k (plus a visible floor)."""
    return 0.02 + 0.1 * np.sqrt(np.maximum(mu, 0.0))


def plots(effects: tuple[str, ...], dim: int) -> list[str]:
    """The plots (``/series/<plot>``) a run with these effects fills, in display order."""
    names = [name for name in PLOTS if "contact" in effects or name not in CONTACT_SERIES]
    if dim == 2:
        names.remove("tip_z")
    filled = {PLOTS[name] for name in names}
    return [plot for plot in PLOT_ORDER if plot in filled]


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
    """

    def __init__(self, path: Path, *, scene: Scene, effects: tuple[str, ...], config: dict,
                 version: str, level: str = "full", every: int = 1):
        if level not in LEVELS:
            raise ConfigError("recording.level", f"unknown level {level!r}",
                              f"choose one of {', '.join(LEVELS)} or off")
        if every < 1:
            raise ConfigError("recording.every", f"{every} < 1", "log the curve at least every step (every >= 1)")
        self.path, self.level, self.every = Path(path), level, int(every)
        self.effects, self.dim = tuple(effects), scene.dim
        self.contact = "contact" in self.effects
        self._strips, self._points = (rr.LineStrips2D, rr.Points2D) if self.dim == 2 else (rr.LineStrips3D, rr.Points3D)
        self.stream = rr.RecordingStream(application_id=APPLICATION_ID, recording_id=str(uuid.uuid4()))
        self.stream.save(self.path, default_blueprint=blueprint(self.effects, self.dim))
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
        self._style_shapes()
        self._styled: set[str] = set()
        self._rows: list[dict[str, float]] = []
        self._last: StepRecord | None = None
        self._last_drawn = -1
        self._closed = False
        self._lo = self._hi = None
        self._ranges: dict[str, tuple[float, float]] = {}

    def _set_time(self, record: StepRecord) -> None:
        self.stream.set_time("step", sequence=record.step)
        self.stream.set_time("t", duration=record.t)

    def _send_series(self) -> None:
        """Send the buffered rows of the series as columns, one ``send_columns`` per series."""
        names = dict.fromkeys(name for row in self._rows for name in row
                              if name not in INDEX and (self.contact or name not in CONTACT_SERIES))
        for name in names:
            rows = [row for row in self._rows if name in row]
            values = np.array([row[name] for row in rows], dtype=float)
            finite = values[np.isfinite(values)]
            if finite.size:
                plot = PLOTS.get(name, name)
                lo, hi = self._ranges.get(plot, (np.inf, -np.inf))
                self._ranges[plot] = (min(lo, float(finite.min())), max(hi, float(finite.max())))
            path = series_path(name)
            if name not in self._styled:
                self.stream.log(path, rr.SeriesLines(names=name, colors=series_color(name)), static=True)
                self._styled.add(name)
            self.stream.send_columns(
                path, indexes=[rr.TimeColumn("step", sequence=[row["step"] for row in rows]),
                               rr.TimeColumn("t", duration=[row["t"] for row in rows])],
                columns=rr.Scalars.columns(scalars=values))
        self._rows.clear()

    def _style_shapes(self) -> None:
        """Colours and stem width, logged once as static: each step then sends only its geometry."""
        self.stream.log("/world/stem", self._strips.from_fields(radii=STEM_RADIUS, colors=STEM_COLOR), static=True)
        if self.contact:
            self.stream.log("/world/contact", self._points.from_fields(colors=CONTACT_COLOR), static=True)

    def _log_shape(self, record: StepRecord) -> None:
        """The curve, the contact set on it and mu_k along arc length (bars one grid step wide)."""
        lo, hi = record.P.min(axis=0), record.P.max(axis=0)
        self._lo = lo if self._lo is None else np.minimum(self._lo, lo)
        self._hi = hi if self._hi is None else np.maximum(self._hi, hi)
        P = record.P.astype(np.float32)
        self.stream.log("/world/stem", self._strips.from_fields(strips=[P]))
        if self.contact:
            self.stream.log("/world/contact", self._points.from_fields(
                positions=P[record.chi], radii=contact_radii(record.mu).astype(np.float32)))
            # Bars at the contact nodes only (mu_k vanishes elsewhere), between two empty bars at
            # the root and the tip that keep the axis on the whole stem: a few values per step.
            s = arc_lengths(P)
            at = np.concatenate(([0.0], s[record.chi], [s[-1]]))
            masses = np.concatenate(([0.0], record.mu, [0.0]))
            self.stream.log("/mu", rr.BarChart.from_fields(values=masses, abscissa=at, widths=[s[-1] / (len(s) - 1)],
                                                           color=CONTACT_COLOR))
        self._last_drawn = record.step

    def log_step(self, record: StepRecord) -> None:
        """Log one step: its series always, its curve when the level and ``every`` ask for it."""
        if self._closed:
            raise RuntimeError(f"{self.path} is closed")
        self._rows.append(record.scalars())
        if len(self._rows) >= SERIES_BATCH:
            self._send_series()
        if self.level == "full" and record.step % self.every == 0:
            self._set_time(record)
            self._log_shape(record)
        self._last = record

    def close(self, summary: RunSummary) -> None:
        """Log the last step's curve if it was skipped, the summary, then flush and finish the file.

        Idempotent: later calls do nothing.  After it the file has its footer
        (``rerun rrd verify`` passes) and can be read back.
        """
        if self._closed:
            return
        self._send_series()
        if self._last is not None and self._last_drawn != self._last.step:
            self._set_time(self._last)
            self._log_shape(self._last)
        if self._lo is not None:
            self.stream.send_blueprint(blueprint(self.effects, self.dim, (self._lo, self._hi), self._ranges))
        self.stream.send_property("summary", rr.AnyValues(
            status=summary.status, message=summary.message, steps=summary.steps, t_end=summary.t_end,
            effects=", ".join(summary.effects)))
        self.stream.flush()
        self.stream.disconnect()
        self._closed = True
