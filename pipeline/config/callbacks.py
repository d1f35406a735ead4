"""Hydra callbacks: check a single run's composed config before it starts, and aggregate a ``-m``
sweep when it ends, or when a signal stops it.

Both are registered in ``conf/config.yaml`` under ``hydra.callbacks``.

:class:`CheckRun` checks the config of a single run
(:func:`pipeline.config.checks.check`, then its values as the run would build
them, :func:`pipeline.config.build.build`) on Hydra's own composition of it,
before Hydra writes anything, and refuses it as a command line is refused
before Hydra starts: one line, exit status 2.  It notes the run directory
(:data:`RUN_DIR`), so that what Hydra leaves there when it cannot write its
own files (a full disk) can be taken away.

:class:`AggregateSweep`, after the last job (with any launcher:
``on_multirun_end`` runs in the parent process), writes ``runs.parquet`` and
``runs.csv`` into the sweep directory, as ``python -m pipeline.tables.aggregate``
would, and makes the sweep exit 1 when a job did not finish (its row says why;
the other jobs' results are all kept).  At the start of a sweep it notes the
sweep directory and the planned jobs (:data:`ACTIVE`), so that a sweep stopped
by Ctrl-C, SIGTERM or SIGHUP (:func:`stop_sweep`, called by ``python -m
pipeline``) still writes its table: the finished jobs as rows, the stopped one
``interrupted``, the ones not run ``not_started``.

A sweep whose jobs run in processes of their own on this machine
(:data:`LOCAL_LAUNCHERS`: joblib, submitit_local) is stopped through its jobs, not in its own
process, where the launcher would kill them mid-write (joblib kills its workers
when the call it waits in raises): a :class:`pipeline.run.signals.SignalThread`
takes the stop signals, marks the sweep stopped (the file :data:`STOPPED` in the
sweep directory) and passes each signal on to the running jobs, the processes
named by the claims (:data:`pipeline.config.run_dir.CLAIM`) of the job folders
without a summary.  Each job ends ``interrupted`` with its outputs, as in a
serial sweep; a job that starts after the mark does not run
(:func:`sweep_stopped`, asked after the job claimed its folder, so that no job
misses both the mark and the signal).  When the launcher has returned, the sweep
stops as a serial one does; if the jobs have not ended :data:`STOP_GRACE_SECONDS`
after the signal, it stops at once (the launcher kills them).
"""
from __future__ import annotations

import logging
import os
import signal
import sys
from dataclasses import dataclass
from pathlib import Path

from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

from stemsolver import ConfigError, Status

from ..run.signals import Interrupted, SignalThread
from ..tables.aggregate import TABLE, aggregate
from .build import build
from .checks import check, refuse
from .hydra_internals import sweep_jobs
from .run_dir import CLAIM, claim

log = logging.getLogger(__name__)


#: Statuses of a job that make the whole sweep exit non-zero (a breakdown is an outcome, not a fault).
FAULTS = (Status.FAILED, Status.INTERRUPTED, Status.MISSING, Status.NOT_STARTED, Status.UNREADABLE)


#: The launchers that run the jobs in processes of their own on this machine, started by the sweep's.
LOCAL_LAUNCHERS = ("hydra_plugins.hydra_joblib_launcher.joblib_launcher.JoblibLauncher",
                   "hydra_plugins.hydra_submitit_launcher.submitit_launcher.LocalLauncher")
#: The mark of a sweep stopped by a signal while its jobs ran in other processes; it holds the signal's name.
STOPPED = ".sweep-stopped"
#: How long a stopped sweep waits for its jobs to write their outputs: more than the longest bounded wait of a
#: run's close (the recording's flush and finish, ``pipeline.recording.writer.FILE_FLUSH_SECONDS`` and
#: ``DISCONNECT_SECONDS``, 45 s in all).
STOP_GRACE_SECONDS = 120.0


@dataclass
class Sweep:
    root: Path
    jobs: list[str]  # the overrides of each planned job, in job-number order
    signals: SignalThread | None = None  # the jobs run in other processes: stop signals are passed on to them


#: The sweep running in this process, if any (set by ``on_multirun_start``).
ACTIVE: list[Sweep] = []
#: The single run's directory and the highest folder of its path that the run makes, None when the directory
#: was there before (set by ``on_run_start``).
RUN_DIR: list[tuple[Path, Path | None]] = []


def planned_jobs(config: DictConfig) -> list[str]:
    """The overrides of every job of the sweep, as the basic sweeper expands them
    (the experiment's ``hydra.sweeper.params`` first, then the command line)."""
    params = config.hydra.sweeper.get("params")
    params = OmegaConf.to_container(params, resolve=True) if params else {}
    arguments = [f"{k}={v}" for k, v in params.items()] + list(config.hydra.overrides.task)
    return sweep_jobs(arguments)


def report(table, root: Path, stopped: str | None = None) -> bool:
    """Log the sweep's counts; print one line and return True if a job did not finish."""
    log.info("%d runs (%s) -> %s.parquet, .csv", len(table),
             ", ".join(f"{n} {s}" for s, n in table["status"].value_counts().items()), root / TABLE)
    faulty = table[table["status"].isin(FAULTS)]
    if stopped:
        print(f"sweep: stopped by {stopped}: {len(table) - len(faulty)} of {len(table)} runs finished "
              f"({', '.join(f'{n} {s}' for s, n in faulty['status'].value_counts().items())}); "
              f"the table is {root / TABLE}.csv", file=sys.stderr)
    elif len(faulty):
        print(f"sweep: {len(faulty)} of {len(table)} runs did not finish ({', '.join(sorted(set(faulty['status'])))}); "
              f"the others' results are in {root / TABLE}.csv", file=sys.stderr)
    return bool(len(faulty))


def stop_sweep(signal_name: str) -> bool:
    """Write the table of the sweep stopped by ``signal_name``; False when no sweep was running."""
    if not ACTIVE:
        return False
    sweep = ACTIVE.pop()
    table = aggregate(sweep.root, planned=sweep.jobs, reason=f"the sweep was stopped by {signal_name} before this job")
    report(table, sweep.root, stopped=signal_name)
    (sweep.root / STOPPED).unlink(missing_ok=True)
    return True


def jobs_in_child_processes(hydra: DictConfig) -> bool:
    """Whether the sweep's launcher (of the ``hydra`` node) runs its jobs in processes the sweep's process starts
    (:data:`LOCAL_LAUNCHERS`)."""
    return hydra.launcher._target_ in LOCAL_LAUNCHERS


def sweep_stopped(root: Path) -> bool:
    """Whether the sweep in ``root`` was stopped by a signal (:data:`STOPPED`): a job not yet started is not run."""
    return (Path(root) / STOPPED).exists()


def stop_jobs(root: Path, signum: int) -> None:
    """Mark the sweep in ``root`` stopped (at the first signal), then send ``signum`` to every running job of it:
    the process that claimed a job folder without a summary, if it is in this sweep's process group."""
    try:
        with open(root / STOPPED, "x") as mark:
            mark.write(signal.Signals(signum).name + "\n")
    except FileExistsError:
        pass
    except OSError as error:  # no mark: the jobs not started yet run, and are stopped by a later signal
        log.error("the sweep could not be marked stopped: %s", error)
    for claimed in root.glob(f"*/{CLAIM}"):
        if (claimed.parent / "summary.json").exists():
            continue
        try:
            pid = int(claimed.read_text())
            if os.getpgid(pid) == os.getpgrp():
                os.kill(pid, signum)
        except (ValueError, OSError):  # a claim being written, or a job that has just ended
            continue


class CheckRun(Callback):
    def on_run_start(self, config: DictConfig, **kwargs) -> None:
        """Exit 2 with one line if the run's config is refused (its keys and reach, :func:`check`; its
        values, by the solver's own validation in :func:`pipeline.config.build.build`), or if another run
        claimed its directory first (:func:`pipeline.config.run_dir.claim`); nothing is written yet."""
        overrides = OverridesParser.create().parse_overrides(list(config.hydra.overrides.hydra))
        run_dir = Path(str(config.hydra.run.dir)).absolute()
        missing = [p for p in (run_dir, *run_dir.parents) if not p.exists()]
        try:
            check(config, overrides, "hydra.run.dir")
            build(config)
            claim(run_dir)
        except ConfigError as error:
            refuse(error)
        RUN_DIR[:] = [(run_dir, missing[-1] if missing else None)]


class AggregateSweep(Callback):
    def on_multirun_start(self, config: DictConfig, **kwargs) -> None:
        """Note the sweep; when its jobs run in other processes, take the stop signals to pass them on."""
        root = Path(config.hydra.sweep.dir).absolute()
        sweep = Sweep(root, planned_jobs(config))
        if jobs_in_child_processes(config.hydra):
            sweep.signals = SignalThread(lambda signum: stop_jobs(root, signum), STOP_GRACE_SECONDS)
            sweep.signals.start()
        ACTIVE[:] = [sweep]

    def on_multirun_end(self, config: DictConfig, **kwargs) -> None:
        """Write the sweep's table; exit 1 with one line if any job failed, was interrupted or is missing.
        A sweep stopped by a signal (its jobs in other processes) stops now, as a serial sweep does."""
        if ACTIVE and ACTIVE[-1].signals is not None:
            ACTIVE[-1].signals.stop()
            if ACTIVE[-1].signals.caught:
                raise Interrupted(ACTIVE[-1].signals.caught[0])
        sweep = ACTIVE.pop() if ACTIVE else Sweep(Path(config.hydra.sweep.dir), [])
        table = aggregate(sweep.root, planned=sweep.jobs)
        if report(table, sweep.root):
            sys.exit(1)
