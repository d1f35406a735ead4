"""Structured configs: the schema of every Hydra config of the pipeline.

Registered with Hydra's ConfigStore as the schema of ``conf/config.yaml`` and
its groups, so a wrong type fails at composition.  The model and solver
schemas are derived from the solver's own option types
(:class:`stemsolver.Model` with :class:`stemsolver.Clinging` flattened into
``clinging: bool, gamma, delta0``; :class:`stemsolver.SolverOptions`), so every
default is written once, in :mod:`stemsolver.problem.model`; the YAML files set only
what differs from it.  The obstacle schema is derived from the registered
shapes (:data:`stemsolver.shapes.SHAPES`): its fields are those of every
configurable shape.  Shapes, initial stems and schemes are chosen by
registered names (no ``_target_``).  The checks of a config against this schema
are :mod:`pipeline.config.checks`.
"""
from __future__ import annotations

import dataclasses
import secrets
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING, OmegaConf

from stemsolver import Clinging, Model, SolverOptions
from stemsolver import shapes

#: The config folder of the package: ``conf/`` of the repository, carried by the package as ``pipeline/conf``
#: (a link in a checkout, resolved here to ``conf/``; the files in a wheel), so that an installed package finds
#: it from any folder.
CONF_DIR = (Path(__file__).resolve().parents[1] / "conf").resolve()
#: The groups of a run's parameters: the keys a command line may set outside ``hydra``, and the
#: summary's parameter columns (``model.gamma``, ...).
PARAMETER_GROUPS = ("scene", "model", "solver", "recording")


def _schema_fields(cls) -> list[tuple]:
    """``cls``'s dataclass fields as (name, type, field) for ``make_dataclass``, defaults kept;
    ``X | None`` becomes ``Optional[X]`` (what OmegaConf reads)."""
    hints = typing.get_type_hints(cls)
    out = []
    for f in dataclasses.fields(cls):
        kind = hints[f.name]
        args = typing.get_args(kind)
        if type(None) in args:
            kind = Optional[next(a for a in args if a is not type(None))]
        out.append((f.name, kind, field(default=f.default)))
    return out


def _derived(name: str, fields_: list[tuple], doc: str):
    cls = dataclasses.make_dataclass(name, fields_)
    cls.__module__, cls.__qualname__, cls.__doc__ = __name__, name, doc
    return cls


#: The shapes a config can give, by name (aliases included).
SHAPES = {name: cls for name, cls in shapes.SHAPES.items() if cls.configurable}


def _config_type(kind):
    """The config's type of a shape field's type: a tuple of X is a list of X."""
    if typing.get_origin(kind) is tuple:
        return list[_config_type(typing.get_args(kind)[0])]
    return kind


def _obstacle_fields() -> dict[str, type]:
    """Every field of the configurable shapes with its config type; a name means one type in every shape."""
    out: dict[str, type] = {}
    for cls in SHAPES.values():
        hints = typing.get_type_hints(cls)
        for name in cls.config_fields():
            kind = _config_type(hints[name])
            if out.setdefault(name, kind) != kind:
                raise TypeError(f"the field {name!r} of {cls.__name__} is a {kind}, of another shape a {out[name]}")
    return out


def _obstacle_doc() -> str:
    names: dict[type, list[str]] = {}
    for name, cls in SHAPES.items():
        names.setdefault(cls, []).append(name)
    return ("One obstacle; ``shape`` is a name of :data:`SHAPES`, given with exactly that shape's fields:\n\n"
            + "\n".join(f"- {'/'.join(aliases)}: {', '.join(cls.config_fields())}" for cls, aliases in names.items()))


ObstacleConf = _derived(
    "ObstacleConf", [("shape", str, field(default=MISSING)),
                     *((name, Optional[kind], field(default=None)) for name, kind in _obstacle_fields().items())],
    _obstacle_doc())
OBSTACLE_FIELDS = tuple(f.name for f in dataclasses.fields(ObstacleConf) if f.name != "shape")


@dataclass
class StemConf:
    """The initial stem P(t0, .): a straight one (length, direction) or a graph x = sum_i c_i y^i
    (coefficients, y_range), re-parameterised by arc length.

    shape: straight or graph; length: the straight stem's length [length];
    direction: the straight stem's direction, 2 (planar) or 3 (spatial) components [-];
    coefficients: c_0, c_1, ... of the graph, the paper's x = 1 - (y - 1)^2 is [0, 2, -1] [-];
    y_range: [y_start, y_end] of the graph [length].
    """

    shape: str = "straight"
    length: float = 0.1
    direction: list[float] = field(default_factory=lambda: [0.0, 1.0])
    coefficients: list[float] = field(default_factory=lambda: [0.0, 2.0, -1.0])
    y_range: list[float] = field(default_factory=lambda: [0.0, 1.0])


@dataclass
class SceneConf:
    """The initial stem and the obstacles.

    stem: the initial stem (scene.stem.*); obstacles: a list of obstacles, each {shape: NAME, its fields}.
    """

    stem: StemConf = field(default_factory=StemConf)
    obstacles: list[ObstacleConf] = field(default_factory=list)


_model = _schema_fields(Model)
_at = [name for name, _, _ in _model].index("clinging")
ModelConf = _derived(
    "ModelConf", [*_model[:_at], ("clinging", bool, field(default=False)), *_schema_fields(Clinging), *_model[_at + 1:]],
    "Constants of (PSD)/(PSD2), those of stemsolver.Model.\n\n"
    "clinging: true for a vine (psi of (F2), with gamma and delta0), false for a tree stem "
    "(no psi, and gamma, delta0 must keep their defaults).")
SolverConf = _derived(
    "SolverConf", _schema_fields(SolverOptions),
    "Grid, time step (null: dt = ds), final time, scheme, push-out controls and the size limit "
    "(``force``): those of stemsolver.SolverOptions.")


@dataclass
class RecordingConf:
    """What goes into ``recording.rrd`` (:mod:`pipeline.recording.recording`), and a live viewer
    (:mod:`pipeline.recording.viewer`).

    level: full (the curve, the contact set, mu and the time series), series (the time series and
    the final curve only) or off (no recording);
    every: the curve is logged every every-th step, and the last [steps];
    live: also stream to a viewer, spawn (native), serve (web viewer) or connect (to the one at url);
    url: the viewer to connect to; port: gRPC port of a started viewer, 0: a free one;
    web_port: HTTP port of a served web viewer, 0: a free one.
    """

    level: str = "full"
    every: int = 5
    live: Optional[str] = None
    url: Optional[str] = None
    port: int = 9876
    web_port: int = 9090


@dataclass
class PipelineConf:
    """A run: the experiment's name, the progress bar, the run directory, and the four groups.

    experiment: the experiment's name (set by its file in conf/experiment/); progress: a progress bar,
    null: on a terminal only, true or false to force it.
    """

    experiment: str = "default"
    output_dir: str = MISSING
    progress: Optional[bool] = None
    scene: SceneConf = field(default_factory=SceneConf)
    model: ModelConf = field(default_factory=ModelConf)
    solver: SolverConf = field(default_factory=SolverConf)
    recording: RecordingConf = field(default_factory=RecordingConf)


def register() -> None:
    """Register the schema with Hydra's ConfigStore and the ``run_id`` resolver (idempotent).

    ``${run_id:}`` in conf/config.yaml is a random suffix that makes run
    directories unique even for runs started in the same second (on one machine
    or many); cached, so a run resolves it once and the jobs of a sweep (also in
    other processes) see the parent's value.
    """
    OmegaConf.register_new_resolver("run_id", lambda: secrets.token_hex(3), use_cache=True, replace=True)
    cs = ConfigStore.instance()
    cs.store(name="pipeline_schema", node=PipelineConf)
    cs.store(group="scene", name="scene_schema", node=SceneConf)
    cs.store(group="model", name="model_schema", node=ModelConf)
    cs.store(group="solver", name="solver_schema", node=SolverConf)
    cs.store(group="recording", name="recording_schema", node=RecordingConf)


def experiment_names(conf_dir: Path = CONF_DIR) -> list[str]:
    """The names ``experiment=NAME`` accepts: ``conf/experiment/**/*.yaml``, subfolders as ``sub/name``."""
    root = conf_dir / "experiment"
    return sorted(p.relative_to(root).with_suffix("").as_posix() for p in root.rglob("*.yaml"))
