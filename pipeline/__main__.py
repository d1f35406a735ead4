"""``python -m pipeline experiment=NAME [overrides]`` (or ``stemgrowth run ...``): run one experiment (or a ``-m`` sweep).

The run directory is Hydra's (``outputs/...``, or ``multirun/.../N`` per job);
see :mod:`pipeline.run.experiment` for what goes into it.  Before anything is written, the
configuration is checked (:mod:`pipeline.config.checks`: the command line
before Hydra starts, a single run's composed config by the callback
:class:`pipeline.config.callbacks.CheckRun`): an unknown experiment or key, a
config Hydra cannot compose, a ``_target_``, a Hydra setting that reaches
beyond the run, outputs moved out of the run directory or a used or
unwritable run directory stop with one line and exit 2.  Hydra's own files
that cannot be written (a full disk) stop with one line and exit 1, and the
run directory is taken away.  A run that fails or is interrupted prints one
line and exits non-zero (128 + the signal's number when a signal stopped it).
In a sweep each job writes its own summary and a failed job does not stop the
others; Ctrl-C, SIGTERM or SIGHUP stops the whole sweep, whose table
(:mod:`pipeline.config.callbacks`) then keeps the finished jobs and marks the rest.
With a launcher that runs the jobs in processes of their own (joblib, submitit_local)
the signal is passed on to the running jobs, each of which ends ``interrupted``
with its outputs, and a job that starts after it does not run.
"""
from __future__ import annotations

import gc
import sys

if __name__ == "__main__":
    gc.disable()  # until Hydra starts (resume_collector)

import logging
import os
import shutil
import signal
from contextlib import contextmanager
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig

from .config import callbacks
from .config.checks import composition_error, refuse
from .config.compose import COMPOSITION_ERRORS, check_command_line
from .config import help as help_page
from .config.run_dir import CLAIM, claim
from .config.schema import CONF_DIR, register
from .run.experiment import run_experiment
from .run.signals import Interrupted, exit_code, stop_on_signals
from stemsolver import ConfigError, Status

register()
help_page.register()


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


@hydra.main(version_base="1.3", config_path=str(CONF_DIR), config_name="config")
def main(cfg: DictConfig) -> dict:
    hydra_cfg = HydraConfig.get()
    sweep = hydra_cfg.mode == RunMode.MULTIRUN
    progress = cfg.progress
    if progress is None and (sweep or os.environ.get("CI")):
        progress = False
    in_child = sweep and callbacks.jobs_in_child_processes(hydra_cfg)
    try:
        if in_child:  # claimed before the sweep's mark is read (pipeline.config.callbacks: no job misses both)
            claim(Path(cfg.output_dir))
            if callbacks.sweep_stopped(hydra_cfg.sweep.dir):
                take_away_hydra_files(Path(cfg.output_dir), Path(cfg.output_dir))
                return None
        row = run_experiment(cfg, hydra_cfg.overrides.task, progress)
    except ConfigError as error:  # the run directory holds another run or cannot be written
        refuse(error)
    if sweep and not in_child and row["status"] == Status.INTERRUPTED:  # stop the sweep, not only this job
        raise Interrupted(signal.Signals[row["signal"]])
    code = exit_code(row)
    if code and not sweep:
        print(f"{row['status']}: {row['message'] or 'an output could not be written'}"
              + (f" ({row['output_errors']})" if row.get("output_errors") else ""), file=sys.stderr)
        sys.exit(code)
    return row


@contextmanager
def hydra_errors_raised():
    """Hydra's errors raised to the caller in this block, not printed as tracebacks (``HYDRA_FULL_ERROR``)."""
    previous = os.environ.get("HYDRA_FULL_ERROR")
    os.environ["HYDRA_FULL_ERROR"] = "1"
    try:
        yield
    finally:
        if previous is None:
            del os.environ["HYDRA_FULL_ERROR"]
        else:
            os.environ["HYDRA_FULL_ERROR"] = previous


def take_away_hydra_files(run_dir: Path, top: Path | None) -> None:
    """Remove what Hydra wrote into ``run_dir`` (``.hydra/``, the log, the run's claim) for a run that does not
    run, and the folders up to ``top`` that the run made (None: none); a directory holding anything else is left
    as it is."""
    contents = list(run_dir.iterdir()) if run_dir.is_dir() else []
    if not all(p.name in (".hydra", CLAIM) or p.suffix == ".log" for p in contents):
        return
    logging.shutdown()
    for path in contents:
        shutil.rmtree(path) if path.is_dir() else path.unlink()
    if top is not None:
        for folder in (run_dir, *run_dir.parents):
            if not folder.is_dir() or any(folder.iterdir()):
                break  # another run's folder beside it
            folder.rmdir()
            if folder == top:
                break


def cli(argv: list[str]) -> None:
    """The command: checks, then Hydra, with stop signals raising :class:`pipeline.run.signals.Interrupted`."""
    try:
        argv = check_command_line(argv)
    except ConfigError as error:
        refuse(error)
    sys.argv[1:] = argv  # Hydra reads its command line from sys.argv
    resume_collector()
    with stop_on_signals() as stop:
        try:
            stop.raise_pending()
            with hydra_errors_raised():
                main()
        except KeyboardInterrupt as interrupt:
            name = getattr(interrupt, "signal", "SIGINT")
            if not callbacks.stop_sweep(name):
                print(f"interrupted: by {name}", file=sys.stderr)
            sys.exit(128 + signal.Signals[name])
        except COMPOSITION_ERRORS as error:  # a config Hydra cannot compose: refused before anything is written
            refuse(composition_error(error))
        except OSError as error:  # Hydra's own files (the run directory, .hydra/, the log) cannot be written
            if callbacks.RUN_DIR:
                take_away_hydra_files(*callbacks.RUN_DIR.pop())
            where = Path(error.filename).name if error.filename else "the run directory"
            print(f"failed: Hydra could not write {where} ({error.strerror or error}); nothing was run; "
                  "free some space, or give a writable hydra.run.dir", file=sys.stderr)
            sys.exit(1)


if __name__ == "__main__":
    cli(sys.argv[1:])
