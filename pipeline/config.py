"""Structured configs: the schema of every Hydra config of the pipeline.

Registered with Hydra's ConfigStore as the schema of ``conf/config.yaml`` and
its groups, so a wrong type or an unknown key fails at composition with Hydra's
own message.  Shapes, initial stems and schemes are chosen by registered names
(no ``_target_``): a config file cannot call arbitrary Python.  Domain checks
(radius > 0 and the like) happen when :mod:`pipeline.build` turns a config into
solver objects, with one-line errors that name the field.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING

CONF_DIR = Path(__file__).resolve().parent.parent / "conf"


@dataclass
class ObstacleConf:
    """One obstacle; ``shape`` is a name from ``pipeline.build.SHAPES``.

    disc/ball: center, radius; half_plane/half_space: point, normal (outer);
    capsule: a, b, radius; box: center, half_size.
    """

    shape: str = MISSING
    center: Optional[list[float]] = None
    radius: Optional[float] = None
    point: Optional[list[float]] = None
    normal: Optional[list[float]] = None
    a: Optional[list[float]] = None
    b: Optional[list[float]] = None
    half_size: Optional[list[float]] = None


@dataclass
class StemConf:
    """The initial stem; ``shape`` is a name from ``pipeline.build.STEMS``.

    straight: length, direction; graph: the planar curve x = sum_i c_i y^i
    (``coefficients`` c_0, c_1, ...) for y in ``y_range``, re-parameterised by
    arc length (the paper's x = 1 - (y - 1)^2 is coefficients [0, 2, -1]).
    """

    shape: str = "straight"
    length: float = 0.1
    direction: list[float] = field(default_factory=lambda: [0.0, 1.0])
    coefficients: list[float] = field(default_factory=lambda: [0.0, 2.0, -1.0])
    y_range: list[float] = field(default_factory=lambda: [0.0, 1.0])


@dataclass
class SceneConf:
    stem: StemConf = field(default_factory=StemConf)
    obstacles: list[ObstacleConf] = field(default_factory=list)


@dataclass
class ModelConf:
    """Constants of (PSD)/(PSD2); ``clinging: false`` is a tree stem (no psi)."""

    beta: float = 0.5
    kappa: float = 1.0
    clinging: bool = False
    gamma: float = 0.0
    delta0: float = 0.05
    alpha: float = float("inf")
    c1: float = 1.0
    c2: float = 1.0


@dataclass
class SolverConf:
    """Grid, time step (null: dt = ds), final time, scheme and push-out controls."""

    ds: float = 0.01
    dt: Optional[float] = None
    T: float = 4.0
    scheme: str = "midpoint"
    pushout_tol: float = 1e-3
    pushout_max_iter: int = 100
    contact_margin: float = 1.0
    breakdown_rate: float = 1000.0


@dataclass
class RecordingConf:
    """What goes into ``recording.rrd``: level ``full`` (curve, contact set, mu,
    time series), ``series`` (time series and the final curve only) or ``off``;
    the curve is logged every ``every``-th step.  ``live``: also stream to a
    viewer, ``spawn`` (native), ``serve`` (web viewer) or ``connect`` (to the one
    at ``url``); ``port``/``web_port``: gRPC and HTTP ports of a started viewer
    (0: a free one); see :mod:`pipeline.viewer`."""

    level: str = "full"
    every: int = 5
    live: Optional[str] = None
    url: Optional[str] = None
    port: int = 9876
    web_port: int = 9090


@dataclass
class PipelineConf:
    experiment: str = "default"
    output_dir: str = MISSING
    progress: Optional[bool] = None
    scene: SceneConf = field(default_factory=SceneConf)
    model: ModelConf = field(default_factory=ModelConf)
    solver: SolverConf = field(default_factory=SolverConf)
    recording: RecordingConf = field(default_factory=RecordingConf)


def register() -> None:
    """Register the schema with Hydra's ConfigStore (idempotent)."""
    cs = ConfigStore.instance()
    cs.store(name="pipeline_schema", node=PipelineConf)
    cs.store(group="scene", name="scene_schema", node=SceneConf)
    cs.store(group="model", name="model_schema", node=ModelConf)
    cs.store(group="solver", name="solver_schema", node=SolverConf)
    cs.store(group="recording", name="recording_schema", node=RecordingConf)


def experiment_names(conf_dir: Path = CONF_DIR) -> list[str]:
    """The names ``+experiment=NAME`` accepts: ``conf/experiment/**/*.yaml``, subfolders as ``sub/name``."""
    root = conf_dir / "experiment"
    return sorted(p.relative_to(root).with_suffix("").as_posix() for p in root.rglob("*.yaml"))
