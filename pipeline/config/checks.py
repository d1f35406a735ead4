"""The checks of a configuration: one pipeline, run once per run before anything is written.

A run's configuration is checked in two stages of one pipeline, each with one
entry:

:func:`pipeline.config.compose.check_command_line` (``python -m pipeline ARGS`` before Hydra starts)
    normalises the command line (``experiment=NAME`` as ``+experiment=NAME``,
    ``scene.obstacles[0].radius`` as ``scene.obstacles.0.radius``), parses it,
    refuses an unknown experiment and the overrides :func:`check_overrides`
    refuses, and the config files that would act before Hydra calls the run's
    callbacks (:func:`check_config_files`).  A sweep is composed there, its
    first job, and checked with :func:`check`; a flag that reads configs from
    elsewhere (``--config-dir``) is refused, one that runs nothing (``--help``,
    ``--cfg``, ``-sc``) is left to Hydra.
:func:`check` (a composed config)
    refuses any ``_target_`` but the project's callbacks and Hydra's launcher
    and sweeper plugins, a ``hydra`` setting the product did not write
    (:func:`check_hydra`), outputs moved out of the run directory, a key the
    schema lacks (also one added with ``+``), an interpolation that does not
    resolve, a live viewer's port that is taken, and a run directory that holds a run or cannot be
    written.  A
    single run is checked on Hydra's own composition of it, by the callback
    :class:`pipeline.config.callbacks.CheckRun` before Hydra writes anything; a
    config of the compose API (:func:`pipeline.config.compose.compose`) when it
    is composed.

The values (radius > 0, the resolution against the scene) are checked when
:func:`pipeline.config.build.build` turns the checked config into solver
objects, before the first step.  Every refusal is a
:class:`stemsolver.ConfigError`: one line naming the key and the fix; a refused
command line exits 2 (:func:`refuse`).
"""
from __future__ import annotations

import dataclasses
import difflib
import re
import sys
import typing
from functools import lru_cache
from importlib.resources import files
from pathlib import Path
from typing import NoReturn, Sequence

from omegaconf import DictConfig, ListConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from stemsolver import ConfigError

from .ports import HOST, listening
from .run_dir import ANOTHER, RUN_FILES, check_writable, used_by
from .schema import CONF_DIR, PARAMETER_GROUPS, PipelineConf, experiment_names

#: The only ``_target_`` a config may name: the project's own callbacks; launchers and sweepers are Hydra's plugins.
ALLOWED_TARGETS = re.compile(r"pipeline\.config\.callbacks\.\w+")
PLUGIN_TARGETS = re.compile(r"(hydra\._internal\.core_plugins|hydra_plugins\.\w+)\.\w+\.\w+(Launcher|Sweeper)")
SIMPLE_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]*")
#: The ``hydra`` settings a command line may give (docs/running.md): the launcher and the sweeper (group and
#: parameters), the run and sweep directories, the job's name, the verbosity.
HYDRA_SETTINGS = ("hydra.launcher", "hydra.sweeper", "hydra.run.dir", "hydra.sweep.dir", "hydra.sweep.subdir",
                  "hydra.job.name", "hydra.verbose")
HYDRA_GROUPS = ("hydra/launcher", "hydra/sweeper")
#: Settings that reach beyond the run (files written, environment, code called): only the product's own values.
GUARDED = ("hydra.job_logging", "hydra.hydra_logging", "hydra.job.env_set", "hydra.job.env_copy", "hydra.callbacks")
#: Of those, what Hydra acts on before it calls the run's callbacks: its own logging, the callbacks themselves.
BEFORE_CALLBACKS = ("hydra.hydra_logging", "hydra.callbacks")
#: The one file that writes a guarded setting (the callbacks).
PRIMARY = "config.yaml"
#: Hydra's flags that run a sweep; those that read configs from elsewhere than the product's.
MULTIRUN = ("-m", "--multirun")
SOURCE_FLAGS = ("-cp", "--config-path", "-cn", "--config-name", "-cd", "--config-dir", "--experimental-rerun")
INDEX = re.compile(r"\[(\d+)\]")


def refuse(error: ConfigError) -> NoReturn:
    """Exit as a refused command line does: the one line of ``error`` on stderr, exit status 2."""
    print(error, file=sys.stderr)
    sys.exit(2)


# --- the command line ---------------------------------------------------------------------------------------

def normalise(overrides: Sequence[str]) -> list[str]:
    """``experiment=NAME`` as ``+experiment=NAME`` (the group is not in the defaults, so that both forms work),
    and list indices in a key as Hydra writes them (``scene.obstacles[0].radius`` -> ``scene.obstacles.0.radius``)."""
    out = []
    for override in overrides:
        key, given, value = override.partition("=")
        if given and not key.startswith("-"):
            key = INDEX.sub(r".\1", key)
            key = "+experiment" if key == "experiment" else key
        out.append(key + given + value)
    return out


def _parse(overrides: Sequence[str]):
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException

    parser = OverridesParser.create()
    parsed = []
    for override in overrides:
        try:
            parsed.extend(parser.parse_overrides([override]))
        except HydraException as error:
            message = str(error).splitlines()[0]
            raise ConfigError(override.partition("=")[0] or override, f"cannot be parsed ({message})",
                              "write KEY=VALUE, a list as [a,b], a string with spaces in quotes") from None
    return parsed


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


def _check_override_key(override) -> None:
    """Refuse an override of a parameter the schema lacks, with or without ``+`` (before Hydra's own message)."""
    parts = override.key_or_group.split(".")
    if len(parts) < 2 or parts[0] not in PARAMETER_GROUPS or override.is_delete():
        return
    schema, in_list, where = PipelineConf, False, ""
    for part in parts:
        if in_list and part.isdigit():
            in_list, where = False, f"{where}[{part}]"
            continue
        if schema is None or in_list:
            return
        if part not in [f.name for f in dataclasses.fields(schema)]:
            raise _unknown(part, where, schema)
        schema, in_list = _child_schema(schema, part)
        where = f"{where}.{part}" if where else part


def _check_hydra_override(override) -> None:
    """Refuse an override of a ``hydra`` setting the product does not document (:data:`HYDRA_SETTINGS`)."""
    key = override.key_or_group
    if key.startswith("hydra/"):
        if key not in HYDRA_GROUPS:
            raise ConfigError(key, "is not a Hydra group a run may choose", f"choose {' or '.join(HYDRA_GROUPS)}")
    elif key == "hydra" or key.startswith("hydra."):
        if not any(key == s or key.startswith(s + ".") for s in HYDRA_SETTINGS):
            raise ConfigError(key, "is not a Hydra setting a run may change",
                              f"the settable ones are {', '.join(HYDRA_SETTINGS)} (docs/running.md)")


def check_overrides(overrides: Sequence[str]):
    """Parse ``overrides`` and refuse an unknown parameter, a ``_target_`` and an undocumented ``hydra`` setting;
    the parsed overrides."""
    parsed = _parse(overrides)
    for override in parsed:
        if "_target_" in override.key_or_group or "_target_" in override.input_line.partition("=")[2]:
            raise ConfigError(override.key_or_group, "names Python code (_target_)",
                              "a config cannot call Python; the project's callbacks are set in conf/config.yaml")
        _check_override_key(override)
        _check_hydra_override(override)
    return parsed


def check_experiments(overrides: Sequence[str], conf_dir: Path = CONF_DIR) -> None:
    """Refuse an unknown experiment, listing the available ones (Hydra's own list lacks the subfolders')."""
    names = experiment_names(conf_dir)
    for override in overrides:
        key, given, value = override.partition("=")
        if key.lstrip("+~") != "experiment" or not given or "(" in value:  # sweep functions are Hydra's
            continue
        unknown = [v for v in value.split(",") if v not in names]
        if unknown:
            raise ConfigError("experiment", f"unknown experiment {unknown[0]!r}", f"choose one of {', '.join(names)}")


def _package(path: Path, text: str, conf_dir: Path) -> str:
    """The package a config file's keys go to: its ``# @package`` header, else its group."""
    header = re.search(r"^#\s*@package\s+(\S+)", text, re.MULTILINE)
    package = header.group(1) if header else path.parent.relative_to(conf_dir).as_posix().replace("/", ".")
    return "" if package in ("_global_", ".") else package


def _keys(node, where: str):
    """Every dotted key below ``node`` (a parsed YAML mapping)."""
    if isinstance(node, dict):
        for key, value in node.items():
            path = f"{where}.{key}" if where else str(key)
            yield path
            yield from _keys(value, path)


def check_config_files(conf_dir: Path = CONF_DIR) -> None:
    """Refuse a config file that sets Hydra's own logging or the callbacks (:data:`BEFORE_CALLBACKS`): Hydra acts
    on them before the run's callbacks check the composed config.  Only ``conf/config.yaml`` writes the callbacks."""
    for path in sorted(conf_dir.rglob("*.yaml")):
        if path.parent == conf_dir and path.name == PRIMARY:
            continue
        text = path.read_text()
        if not any(key.rpartition(".")[2] in text for key in BEFORE_CALLBACKS):
            continue
        try:
            node = OmegaConf.to_container(OmegaConf.create(text))
        except OmegaConfBaseException:
            continue  # a file that does not parse is refused when it is composed
        package = _package(path, text, conf_dir)
        for key in _keys(node, package):
            if any(key == g or key.startswith(g + ".") for g in BEFORE_CALLBACKS):
                raise ConfigError(key, f"is set in {path.relative_to(conf_dir.parent).as_posix()}",
                                  "a config file cannot change Hydra's logging or callbacks; remove it")


def composed_as_given(args: Sequence[str]) -> bool:
    """Whether Hydra composes the run of ``args`` as given before it calls the run's callbacks: a single run
    (:func:`check_arguments` refuses sweep values in one).  Then the callback :class:`pipeline.config.callbacks.CheckRun` checks Hydra's own
    composition (one composition less per run); a sweep is composed, its first job, and checked first
    (:func:`pipeline.config.compose.check_command_line`)."""
    return not any(arg in MULTIRUN for arg in args)


def first_job(override) -> str:
    """The override as the first job of a sweep sees it (the first value of ``a=1,2``)."""
    if not override.is_sweep_override():
        return override.input_line
    prefix = "++" if override.is_force_add() else "+" if override.is_add() else ""
    return f"{prefix}{override.key_or_group}={next(iter(override.sweep_string_iterator()))}"


def check_arguments(args: Sequence[str]):
    """The checks of ``python -m pipeline ARGS`` that need no composition; (the arguments normalised, their
    parsed overrides, or None for a command line that runs nothing: ``--help``, ``--cfg job``, ``-sc ...``)."""
    args = normalise(args)
    source = next((a for a in args if a.partition("=")[0] in SOURCE_FLAGS), None)
    if source is not None:
        raise ConfigError(source.partition("=")[0], "replaces the product's configs, and their checks",
                          "put an experiment of your own in conf/experiment/ and give experiment=NAME")
    if any(arg.startswith("-") and arg not in MULTIRUN for arg in args):
        return args, None
    overrides = [a for a in args if a not in MULTIRUN]
    check_experiments(overrides)
    parsed = check_overrides(overrides)
    swept = next((o for o in parsed if o.is_sweep_override()), None)
    if swept is not None and not any(a in MULTIRUN for a in args):
        raise ConfigError(swept.key_or_group, f"has several values ({swept.input_line.partition('=')[2]}) in a single run",
                          "add -m for a sweep, or give one value")
    check_config_files()
    return args, parsed


# --- a composed config --------------------------------------------------------------------------------------

def _targets(node, where: str = ""):
    """(dotted key, value) of every ``_target_`` and logging factory ``()`` below ``node`` (a DictConfig,
    or the plain container of one), unresolved."""
    if isinstance(node, DictConfig):
        node = OmegaConf.to_container(node, resolve=False)
    if isinstance(node, dict):
        items = ((str(k), v) for k, v in node.items())
    elif isinstance(node, list):
        items = ((str(i), v) for i, v in enumerate(node))
    else:
        return
    for key, child in items:
        path = f"{where}.{key}" if where else key
        if key in ("_target_", "()"):
            yield path, child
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


@lru_cache(maxsize=1)
def product_settings() -> dict[str, object]:
    """The values of :data:`GUARDED` the product writes: Hydra's default logging, no environment, and the
    callbacks of ``conf/config.yaml``."""
    def hydra_default(group: str):
        return OmegaConf.to_container(OmegaConf.load(files("hydra.conf") / "hydra" / group / "default.yaml"))

    callbacks = OmegaConf.to_container(OmegaConf.load(CONF_DIR / PRIMARY).hydra.callbacks)
    return {"hydra.job_logging": hydra_default("job_logging"), "hydra.hydra_logging": hydra_default("hydra_logging"),
            "hydra.job.env_set": {}, "hydra.job.env_copy": [], "hydra.callbacks": callbacks}


def _first_difference(given, expected, where: str) -> str:
    """The dotted key at which ``given`` first differs from ``expected`` (containers)."""
    if isinstance(given, dict) and isinstance(expected, dict):
        for key in [*given, *(k for k in expected if k not in given)]:
            if given.get(key, ...) != expected.get(key, ...):
                return _first_difference(given.get(key), expected.get(key), f"{where}.{key}")
    if isinstance(given, list) and isinstance(expected, list) and len(given) == len(expected):
        for i, (a, b) in enumerate(zip(given, expected)):
            if a != b:
                return _first_difference(a, b, f"{where}[{i}]")
    return where


def check_hydra(cfg: DictConfig) -> None:
    """Refuse a value of :data:`GUARDED` that the product did not write (a log handler writing anywhere, an
    environment for the jobs, a callback), and outputs moved out of the run directory."""
    for key, expected in product_settings().items():
        given = OmegaConf.to_container(OmegaConf.select(cfg, key), resolve=False)
        if given != expected:
            raise ConfigError(_first_difference(given, expected, key), "reaches beyond the run (set in a config file "
                              "or an override)", "leave Hydra's logging, environment and callbacks as the product sets them")
    hydra = cfg.hydra
    name = hydra.job.name
    if not isinstance(name, str) or not SIMPLE_NAME.fullmatch(name) or ".." in name:
        raise ConfigError("hydra.job.name", f"{name!r} is not a plain name", "give a name without / or ..")
    for key in ("output_subdir", "sweep.subdir"):
        value = str(OmegaConf.select(hydra, key, throw_on_resolution_failure=False) or "")
        if Path(value).is_absolute() or ".." in Path(value).parts:
            raise ConfigError(f"hydra.{key}", f"{value!r} leaves the run directory", "give a relative path inside it")


def check_keys(node, schema=PipelineConf, where: str = "") -> None:
    """Raise ConfigError for the first key of ``node`` (a composed config) that ``schema`` lacks.

    Hydra's ``+key=value`` adds a key even to a structured config; here it is refused,
    with the list of valid keys (and the nearest one).  The ``hydra`` node is Hydra's own.
    """
    if isinstance(node, (DictConfig, ListConfig)):
        node = OmegaConf.to_container(node, resolve=False)  # the keys as composed, interpolations unresolved
    if isinstance(node, list):
        for i, item in enumerate(node):
            check_keys(item, schema, f"{where}[{i}]")
        return
    if not isinstance(node, dict) or schema is None:
        return
    valid = [f.name for f in dataclasses.fields(schema)]
    for key in node.keys():
        if key == "hydra" and not where:
            continue
        if key not in valid:
            raise _unknown(str(key), where, schema)
        check_keys(node[key], _child_schema(schema, key)[0], f"{where}.{key}" if where else str(key))


def check_resolves(cfg: DictConfig) -> None:
    """Resolve every value outside ``hydra``; an interpolation that cannot be resolved is a one-line error."""
    for group in cfg.keys():
        if group in ("hydra", "output_dir"):
            continue
        try:
            node = cfg[group]
            if isinstance(node, (DictConfig, ListConfig)):
                OmegaConf.to_container(node, resolve=True)
        except OmegaConfBaseException as error:
            key = getattr(error, "full_key", None) or str(group)
            message = str(error).splitlines()[0]
            raise ConfigError(key, f"cannot be resolved ({message})", "give a value, not an interpolation that fails") from None


def check_run_dir(cfg: DictConfig, key: str, given: bool) -> None:
    """Refuse the run directory at ``key`` if it cannot be written, or, ``given`` on the command line, if it
    holds a run (the default is new: ``${run_id:}``); the run claims it later (:mod:`pipeline.config.run_dir`)."""
    run_dir = Path(str(OmegaConf.select(cfg, key, throw_on_resolution_failure=False)))
    if given:
        taken = used_by(run_dir, (*RUN_FILES, "runs.csv", ".hydra"))
        if taken:
            raise ConfigError(key, f"{run_dir} already holds a run ({taken})", ANOTHER)
    check_writable(run_dir, key)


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


def check(cfg: DictConfig, overrides=(), run_dir_key: str | None = None) -> None:
    """The check of a composed config (see the module docstring); its ``hydra`` node, if it has one, too.

    Parameters
    ----------
    cfg : a config composed from ``conf/config.yaml``.
    overrides : its parsed overrides (to tell a run directory given on the command line from the default).
    run_dir_key : ``hydra.run.dir`` or ``hydra.sweep.dir``: the run directory to check (None: none).
    """
    check_targets(cfg)
    if "hydra" in cfg:
        check_hydra(cfg)
    if "hydra" in cfg and OmegaConf.to_container(cfg, resolve=False)["output_dir"] != "${hydra:runtime.output_dir}":
        raise ConfigError("output_dir", "is set by the run directory", "choose the directory with hydra.run.dir=... "
                          "(hydra.sweep.dir=... for -m)")
    check_keys(cfg)
    check_resolves(cfg)
    check_live_ports(cfg)
    if run_dir_key is not None:
        check_run_dir(cfg, run_dir_key, any(o.key_or_group == run_dir_key for o in overrides))


def composition_error(error: Exception) -> ConfigError:
    """A config Hydra could not compose as one line: the key (or the file and line) it names, Hydra's reason
    and its cause's."""
    mark = getattr(error, "problem_mark", None)
    if mark is not None:  # a YAML file that does not parse
        problem = getattr(error, "problem", None) or str(error).splitlines()[0]
        return ConfigError(f"{mark.name}, line {mark.line + 1}", f"is not valid YAML ({problem})", "fix the file")
    cause = error.__cause__ or error.__context__
    key = getattr(cause, "full_key", None) or getattr(error, "full_key", None) or "config"
    reasons: list[str] = []
    for text in (str(error), str(cause) if cause is not None else ""):
        for line in (line.strip().rstrip(".") for line in text.splitlines()):
            if line and not line.startswith(("full_key:", "object_type", "reference_type", "To append")):
                if not any(line in seen for seen in reasons):
                    reasons.append(line)
                break
    return ConfigError(key, "; ".join(reasons) or type(error).__name__, "fix the override or the config file it names")
