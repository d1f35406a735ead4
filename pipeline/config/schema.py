"""Structured configs: the schema of every Hydra config of the pipeline, and the checks of a command line.

Registered with Hydra's ConfigStore as the schema of ``conf/config.yaml`` and
its groups, so a wrong type fails at composition.  The model and solver
schemas are derived from the solver's own option types
(:class:`stemsolver.Model` with :class:`stemsolver.Clinging` flattened into
``clinging: bool, gamma, delta0``; :class:`stemsolver.SolverOptions`), so every
default is written once, in :mod:`stemsolver.problem.model`; the YAML files set only
what differs from it.  The obstacle schema is derived from the registered
shapes (:data:`stemsolver.shapes.SHAPES`): its fields are those of every
configurable shape.  Shapes, initial stems and schemes are chosen by
registered names (no ``_target_``).

:func:`check_keys` refuses a key the schema does not have, also one added with
``+`` (which Hydra lets through); :func:`check_command_line` runs before Hydra
starts and refuses what would otherwise be ignored or unsafe: unknown keys
(with or without ``+``), ``_target_`` anywhere outside the project's own
callbacks (from files or overrides), outputs moved out of the run directory, a
run directory that already holds a run, and interpolations that cannot be
resolved.  The checks of the composed config (:func:`check_composed`) of a
single run are made on Hydra's own composition of it, by the callback
:class:`pipeline.config.callbacks.CheckRun` before anything is written, so that the
config is not composed once more for them.  Domain checks (radius > 0 and the
like) happen when :mod:`pipeline.config.build` turns a config into solver objects.
Every refusal is a :class:`stemsolver.ConfigError`: one line naming the key and
the fix.
"""
from __future__ import annotations

import dataclasses
import difflib
import re
import secrets
import sys
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import NoReturn, Optional

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING, DictConfig, ListConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from stemsolver import Clinging, ConfigError, Model, SolverOptions
from stemsolver import shapes

from .ports import HOST, listening
from .run_dir import ANOTHER, RUN_FILES, check_writable, used_by

CONF_DIR = Path(__file__).resolve().parents[2] / "conf"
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
    """The initial stem; ``shape`` is a name from ``pipeline.config.build.STEMS``.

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


_model = _schema_fields(Model)
_at = [name for name, _, _ in _model].index("clinging")
ModelConf = _derived(
    "ModelConf", [*_model[:_at], ("clinging", bool, field(default=False)), *_schema_fields(Clinging), *_model[_at + 1:]],
    "Constants of (PSD)/(PSD2), those of stemsolver.Model; ``clinging: false`` is a tree stem "
    "(no psi, and gamma, delta0 must keep their defaults).")
SolverConf = _derived(
    "SolverConf", _schema_fields(SolverOptions),
    "Grid, time step (null: dt = ds), final time, scheme, push-out controls and the size limit "
    "(``force``): those of stemsolver.SolverOptions.")


@dataclass
class RecordingConf:
    """What goes into ``recording.rrd``: level ``full`` (curve, contact set, mu,
    time series), ``series`` (time series and the final curve only) or ``off``;
    the curve is logged every ``every``-th step.  ``live``: also stream to a
    viewer, ``spawn`` (native), ``serve`` (web viewer) or ``connect`` (to the one
    at ``url``); ``port``/``web_port``: gRPC and HTTP ports of a started viewer
    (0: a free one); see :mod:`pipeline.recording.viewer`."""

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
    """The names ``+experiment=NAME`` accepts: ``conf/experiment/**/*.yaml``, subfolders as ``sub/name``."""
    root = conf_dir / "experiment"
    return sorted(p.relative_to(root).with_suffix("").as_posix() for p in root.rglob("*.yaml"))


def _unknown(key: str, where: str, schema) -> ConfigError:
    """The error for ``key``, not a field of ``schema`` at ``where``: the nearest key and the valid ones."""
    valid = [f.name for f in dataclasses.fields(schema)]
    near = difflib.get_close_matches(key, valid, n=1)
    prefix = f"{where}." if where else ""
    return ConfigError(prefix + key, f"is not a key of {where or 'the config'}",
                       (f"did you mean {prefix}{near[0]}? " if near else "") + f"valid keys: {', '.join(valid)}")


def _child_schema(schema, key: str):
    """The schema of ``schema.key``: (dataclass or None, whether it is a list of them)."""
    kind = typing.get_type_hints(schema)[key]
    is_list = typing.get_origin(kind) is list
    item = typing.get_args(kind)[0] if is_list else kind
    return (item if dataclasses.is_dataclass(item) else None), is_list


def check_keys(node, schema=PipelineConf, where: str = "") -> None:
    """Raise ConfigError for the first key of ``node`` (a composed config) that ``schema`` lacks.

    Hydra's ``+key=value`` adds a key even to a structured config; here it is refused,
    with the list of valid keys (and the nearest one).  The ``hydra`` node is Hydra's own.
    """
    if isinstance(node, (DictConfig, ListConfig)) and node._is_none():
        return
    if isinstance(node, ListConfig):
        for i, item in enumerate(node):
            check_keys(item, schema, f"{where}[{i}]")
        return
    if not isinstance(node, DictConfig) or schema is None:
        return
    valid = [f.name for f in dataclasses.fields(schema)]
    for key in node.keys():
        if key == "hydra" and not where:
            continue
        if key not in valid:
            raise _unknown(str(key), where, schema)
        check_keys(node._get_node(key), _child_schema(schema, key)[0], f"{where}.{key}" if where else str(key))


#: The only ``_target_`` a config may name: the project's own callbacks; launchers and sweepers are Hydra's plugins.
ALLOWED_TARGETS = re.compile(r"pipeline\.config\.callbacks\.\w+")
PLUGIN_TARGETS = re.compile(r"(hydra\._internal\.core_plugins|hydra_plugins\.\w+)\.\w+\.\w+(Launcher|Sweeper)")
SIMPLE_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]*")


def _targets(node, where: str = ""):
    """(dotted key, value) of every ``_target_`` and logging factory ``()`` below ``node``, unresolved."""
    if isinstance(node, DictConfig):
        items = ((str(k), node._get_node(k)) for k in node.keys())
    elif isinstance(node, ListConfig):
        items = ((str(i), node._get_node(i)) for i in range(len(node)))
    else:
        return
    for key, child in items:
        path = f"{where}.{key}" if where else key
        if key in ("_target_", "()"):
            yield path, child._value()
        else:
            yield from _targets(child, path)


def check_targets(cfg: DictConfig) -> None:
    """Refuse any ``_target_`` but the project's callbacks and Hydra's launcher or sweeper plugins."""
    for path, value in _targets(cfg):
        allowed = (ALLOWED_TARGETS if path.startswith("hydra.callbacks.") else
                   PLUGIN_TARGETS if path in ("hydra.launcher._target_", "hydra.sweeper._target_") else None)
        if allowed is None or not isinstance(value, str) or not allowed.fullmatch(value):
            raise ConfigError(path, f"names Python code ({value!r})",
                              "a config cannot call Python; the project's callbacks are set in conf/config.yaml")


def check_outputs_stay_in_run_dir(cfg: DictConfig) -> None:
    """Refuse overrides that move the tables, the log or Hydra's files out of the run directory."""
    if cfg._get_node("output_dir")._value() != "${hydra:runtime.output_dir}":
        raise ConfigError("output_dir", "is set by the run directory", "choose the directory with hydra.run.dir=... "
                          "(hydra.sweep.dir=... for -m)")
    hydra = cfg.hydra
    name = hydra.job.name
    if not isinstance(name, str) or not SIMPLE_NAME.fullmatch(name) or ".." in name:
        raise ConfigError("hydra.job.name", f"{name!r} is not a plain name", "give a name without / or ..")
    for key in ("output_subdir", "sweep.subdir"):
        value = str(OmegaConf.select(hydra, key, throw_on_resolution_failure=False) or "")
        if Path(value).is_absolute() or ".." in Path(value).parts:
            raise ConfigError(f"hydra.{key}", f"{value!r} leaves the run directory", "give a relative path inside it")
    handler = hydra.job_logging.get("handlers", {}).get("file")
    if handler is not None and handler._get_node("filename")._value() != "${hydra.runtime.output_dir}/${hydra.job.name}.log":
        raise ConfigError("hydra.job_logging.handlers.file.filename", "moves the log out of the run directory",
                          "leave it; the log is <run dir>/pipeline.log")


def check_resolves(cfg: DictConfig) -> None:
    """Resolve every value outside ``hydra``; an interpolation that cannot be resolved is a one-line error."""
    for group in cfg.keys():
        if group in ("hydra", "output_dir"):
            continue
        try:
            node = cfg._get_node(group)
            OmegaConf.to_container(node, resolve=True) if isinstance(node, (DictConfig, ListConfig)) else cfg[group]
        except OmegaConfBaseException as error:
            key = getattr(error, "full_key", None) or str(group)
            message = str(error).splitlines()[0]
            raise ConfigError(key, f"cannot be resolved ({message})", "give a value, not an interpolation that fails") from None


def check_override_keys(overrides) -> None:
    """Refuse an override of a key the schema lacks, with or without ``+`` (before Hydra's own message)."""
    for override in overrides:
        parts = override.key_or_group.split(".")
        if len(parts) < 2 or parts[0] not in PARAMETER_GROUPS or override.is_delete():
            continue
        schema, in_list, where = PipelineConf, False, ""
        for part in parts:
            if in_list and part.isdigit():
                in_list, where = False, f"{where}.{part}"
                continue
            if schema is None or in_list:
                break
            if part not in [f.name for f in dataclasses.fields(schema)]:
                raise _unknown(part, where, schema)
            schema, in_list = _child_schema(schema, part)
            where = f"{where}.{part}" if where else part


def _first_job(override) -> str:
    """The override as the first job of a sweep sees it (the first value of ``a=1,2``)."""
    if not override.is_sweep_override():
        return override.input_line
    prefix = "++" if override.is_force_add() else "+" if override.is_add() else ""
    return f"{prefix}{override.key_or_group}={next(iter(override.sweep_string_iterator()))}"


#: Overrides of what Hydra acts on before a run's callbacks are called: its config search path, its own
#: logging and the callbacks themselves.
BEFORE_CALLBACKS = ("hydra.searchpath", "hydra.hydra_logging", "hydra/hydra_logging", "hydra.callbacks")


def checked_on_hydra_composition(args: list[str], overrides) -> bool:
    """Whether the config of ``args`` can be checked on Hydra's own composition of the run.

    True for a single run without flags or sweep values that leaves
    :data:`BEFORE_CALLBACKS` alone: Hydra composes exactly that run, and reads
    only the project's config files (which name no ``_target_`` but its
    callbacks) before :class:`pipeline.config.callbacks.CheckRun` checks it.  A sweep's
    jobs, ``--cfg``, ``--config-dir`` and the like compose other configs or
    none, and Hydra refuses sweep values in a single run before its callbacks,
    so such a command line is composed and checked first.
    """
    return not any(arg.startswith("-") for arg in args) and \
        not any(o.is_sweep_override() or o.key_or_group.startswith(BEFORE_CALLBACKS) for o in overrides)


def check_command_line(args: list[str]) -> None:
    """Check ``python -m pipeline ARGS`` before Hydra starts (see the module docstring).

    Raises ConfigError.  A command Hydra itself refuses (bad syntax, an unknown
    experiment, a wrong type) is left to Hydra's own message.  The checks of
    the composed config (:func:`check_composed`) of a single run that Hydra
    composes as given (:func:`checked_on_hydra_composition`) are left to the
    callback :class:`pipeline.config.callbacks.CheckRun`: one composition less per run.
    """
    from hydra import compose, initialize_config_dir
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException

    try:
        parsed = OverridesParser.create().parse_overrides([a for a in args if not a.startswith("-")])
    except HydraException:
        return
    check_override_keys(parsed)
    for override in parsed:
        if "_target_" in override.key_or_group or "_target_" in override.input_line.partition("=")[2]:
            raise ConfigError(override.key_or_group, "names Python code (_target_)",
                              "a config cannot call Python; the project's callbacks are set in conf/config.yaml")
    if checked_on_hydra_composition(args, parsed):
        return
    register()
    try:
        with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3", job_name="pipeline"):
            cfg = compose("config", overrides=[_first_job(o) for o in parsed], return_hydra_config=True)
    except (HydraException, OmegaConfBaseException):
        return
    check_composed(cfg, parsed, "hydra.sweep.dir" if "-m" in args or "--multirun" in args else "hydra.run.dir")


def check_composed(cfg: DictConfig, overrides, run_dir_key: str) -> None:
    """Refuse what the composed ``cfg`` (with its ``hydra`` node) would ignore or do unsafely: a ``_target_``,
    outputs moved out of the run directory, an unknown key, an interpolation that does not resolve, and a
    run directory given by ``overrides`` at ``run_dir_key`` that holds a run or cannot be written."""
    check_targets(cfg)
    check_outputs_stay_in_run_dir(cfg)
    check_keys(cfg)
    check_resolves(cfg)
    check_live_ports(cfg)
    if not any(o.key_or_group == run_dir_key for o in overrides):  # the default is unique (${run_id:})
        return
    run_dir = Path(str(OmegaConf.select(cfg, run_dir_key, throw_on_resolution_failure=False)))
    taken = used_by(run_dir, (*RUN_FILES, "runs.csv", ".hydra"))
    if taken:
        raise ConfigError(run_dir_key, f"{run_dir} already holds a run ({taken})", ANOTHER)
    check_writable(run_dir, run_dir_key)


def check_live_ports(cfg: DictConfig) -> None:
    """Refuse a live viewer to be started (``recording.live`` spawn or serve) on a given port that is taken."""
    rec = cfg.get("recording")
    if rec is None or rec.get("live") not in ("spawn", "serve") or rec.get("level") == "off":
        return
    fields = ("recording.port", "recording.web_port") if rec.live == "serve" else ("recording.port",)
    for field in fields:
        port = OmegaConf.select(cfg, field)
        if port and listening(HOST, int(port)):
            raise ConfigError(field, f"port {port} on {HOST} is in use", f"pick another {field}, or 0 for a free one")


def refuse(error: ConfigError) -> NoReturn:
    """Exit as a refused command line does: the one line of ``error`` on stderr, exit status 2."""
    print(error, file=sys.stderr)
    sys.exit(2)


