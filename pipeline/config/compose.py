"""Composing a config with Hydra's compose API, checked; and the check of a command line that needs it.

:func:`compose` is the one place that composes a run's config outside
``@hydra.main`` (the studies, the reference suite, the tests, and the check of
a command line before Hydra starts); inside a running Hydra app (a batch job)
it composes with that app's search path.  A config it cannot compose (an
unknown key, a wrong type, an unknown experiment, a YAML file that does not
parse) is a one-line :class:`stemsolver.ConfigError`, and every config it
returns has passed :func:`pipeline.config.checks.check`.

:func:`check_command_line` is the entry of the checks of ``python -m pipeline
ARGS`` before Hydra starts (:mod:`pipeline.config.checks`).
"""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

import yaml
from hydra.errors import HydraException
from omegaconf import DictConfig
from omegaconf.errors import OmegaConfBaseException

from .checks import (MULTIRUN, check, check_arguments, check_overrides, composed_as_given, composition_error, first_job,
                     normalise)
from .schema import CONF_DIR, register

#: What Hydra raises for a config it cannot compose.
COMPOSITION_ERRORS = (HydraException, OmegaConfBaseException, yaml.YAMLError)


def compose(overrides: Sequence[str] = (), output_dir: str | Path | None = None, *, hydra: bool = False,
            run_dir_key: str | None = None) -> DictConfig:
    """The config ``python -m pipeline OVERRIDES`` runs, checked.

    Parameters
    ----------
    overrides : command-line overrides (``experiment=two_obstacles``, ``model.gamma=4``).
    output_dir : the run directory, which the compose API does not fill (None: the interpolation is left).
    hydra : keep the ``hydra`` node (the launcher, the run directory, the callbacks).
    run_dir_key : with ``hydra``, the run directory to check (``hydra.run.dir`` or ``hydra.sweep.dir``).

    Raises
    ------
    stemsolver.ConfigError
        a config that cannot be composed, or that :func:`pipeline.config.checks.check` refuses.
    """
    from hydra import compose as hydra_compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    overrides = normalise([*overrides, *([f"output_dir={output_dir}"] if output_dir is not None else [])])
    parsed = check_overrides(overrides)
    register()
    try:
        if GlobalHydra.instance().is_initialized():
            cfg = hydra_compose("config", overrides=overrides, return_hydra_config=hydra)
        else:
            with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3", job_name="pipeline"):
                cfg = hydra_compose("config", overrides=overrides, return_hydra_config=hydra)
    except COMPOSITION_ERRORS as error:
        raise composition_error(error) from None
    check(cfg, parsed, run_dir_key)
    return cfg


def check_command_line(args: Sequence[str]) -> list[str]:
    """Check ``python -m pipeline ARGS`` before Hydra starts; the arguments as Hydra is to see them.

    The checks that need no composition first (:func:`pipeline.config.checks.check_arguments`); a command
    line that Hydra would not compose as given (:func:`pipeline.config.checks.composed_as_given`: a sweep,
    a flag) is then composed, its first job, and checked.  Raises :class:`stemsolver.ConfigError`.
    """
    args, parsed = check_arguments(args)
    if parsed is not None and not composed_as_given(args):
        multirun = any(arg in MULTIRUN for arg in args)
        compose([first_job(o) for o in parsed], hydra=True, run_dir_key="hydra.sweep.dir" if multirun else "hydra.run.dir")
    return args
