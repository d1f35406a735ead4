"""``python -m pipeline +experiment=NAME [overrides]``: run one experiment (or a ``-m`` sweep).

The run directory is Hydra's (``outputs/...``, or ``multirun/.../N`` per job);
see :mod:`pipeline.run.experiment` for what goes into it.  Before anything is written, the
command line is checked (:func:`pipeline.config.schema.check_command_line` before
Hydra starts, and a single run's composed config by the callback
:class:`pipeline.config.callbacks.CheckRun`): an unknown experiment or key, a
``_target_``, outputs moved out of the run directory or a used run directory
stop with one line and exit 2.  A run that fails or is interrupted prints one
line and exits non-zero (128 + the signal's number when a signal stopped it).
In a sweep each job writes its own summary and a failed job does not stop the
others; Ctrl-C, SIGTERM or SIGHUP stops the whole sweep, whose table
(:mod:`pipeline.config.callbacks`) then keeps the finished jobs and marks the rest.
"""
from __future__ import annotations

import gc
import sys

if __name__ == "__main__":
    gc.disable()  # until Hydra starts (resume_collector)

import os
import signal

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig

from .config import callbacks
from .run.experiment import run_experiment
from .run.signals import Interrupted, exit_code, stop_on_signals
from .config.schema import check_command_line, experiment_names, refuse, register
from stemsolver import ConfigError, Status

register()


def check_experiments(argv: list[str]) -> None:
    """Exit with one line listing the available experiments if ``argv`` names an unknown one.

    Hydra's own message lists only the top folder of ``conf/experiment/``; this
    one lists the subfolders' experiments too.  Sweep functions such as
    ``choice(...)`` are left to Hydra.
    """
    names = experiment_names()
    for arg in argv:
        key, given, value = arg.partition("=")
        if key.lstrip("+~") != "experiment" or not given or "(" in value:
            continue
        unknown = [v for v in value.split(",") if v not in names]
        if unknown:
            print(f"experiment: unknown experiment {unknown[0]!r}; choose one of {', '.join(names)}",
                  file=sys.stderr)
            sys.exit(2)


def resume_collector() -> None:
    """Turn the garbage collector back on (the command starts with it off), the start-up's objects frozen.

    The imports (numba, pandas, Hydra) make a few hundred thousand objects that
    live as long as the process, and little garbage; the collector would
    traverse them again and again, a part (``benchmarks/ARCHIVE.md``, *Start-up of a warm run*) of the command's
    start.  :func:`gc.freeze` keeps them out of every later collection (Hydra's
    compositions, the run, a sweep's jobs).
    """
    gc.freeze()
    gc.enable()


@hydra.main(version_base="1.3", config_path="../conf", config_name="config")
def main(cfg: DictConfig) -> dict:
    hydra_cfg = HydraConfig.get()
    sweep = hydra_cfg.mode == RunMode.MULTIRUN
    progress = cfg.progress
    if progress is None and (sweep or os.environ.get("CI")):
        progress = False
    try:
        row = run_experiment(cfg, hydra_cfg.overrides.task, progress)
    except ConfigError as error:  # the run directory holds another run or cannot be written
        refuse(error)
    if sweep and row["status"] == Status.INTERRUPTED:  # stop the sweep, not only this job
        raise Interrupted(signal.Signals[row["signal"]])
    code = exit_code(row)
    if code and not sweep:
        print(f"{row['status']}: {row['message']}" + (f" ({row['output_errors']})" if row.get("output_errors") else ""),
              file=sys.stderr)
        sys.exit(code)
    return row


def cli(argv: list[str]) -> None:
    """The command: checks, then Hydra, with stop signals raising :class:`pipeline.run.experiment.Interrupted`."""
    check_experiments(argv)
    try:
        check_command_line(argv)
    except ConfigError as error:
        refuse(error)
    resume_collector()
    with stop_on_signals():
        try:
            main()
        except KeyboardInterrupt as interrupt:
            name = getattr(interrupt, "signal", "SIGINT")
            if not callbacks.stop_sweep(name):
                print(f"interrupted: by {name}", file=sys.stderr)
            sys.exit(128 + signal.Signals[name])


if __name__ == "__main__":
    cli(sys.argv[1:])
