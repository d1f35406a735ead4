"""Hydra callbacks: check a single run's composed config before it starts, and aggregate a ``-m``
sweep when it ends, or when a signal stops it.

Both are registered in ``conf/config.yaml`` under ``hydra.callbacks``.

:class:`CheckRun` checks the config of a single run
(:func:`pipeline.config.schema.check_composed`) on Hydra's own composition of it,
before Hydra writes anything, and refuses it as a command line is refused
before Hydra starts: one line, exit status 2.

:class:`AggregateSweep`, after the last job (with any launcher:
``on_multirun_end`` runs in the parent process), writes ``runs.parquet`` and
``runs.csv`` into the sweep directory, as ``python -m pipeline.tables.aggregate``
would, and makes the sweep exit 1 when a job did not finish (its row says why;
the other jobs' results are all kept).  At the start of a sweep it notes the
sweep directory and the planned jobs (:data:`ACTIVE`), so that a sweep stopped
by Ctrl-C, SIGTERM or SIGHUP (:func:`stop_sweep`, called by ``python -m
pipeline``) still writes its table: the finished jobs as rows, the stopped one
``interrupted``, the ones not run ``not_started``.
"""
from __future__ import annotations

import logging
import sys
from dataclasses import dataclass
from pathlib import Path

from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

from stemsolver import ConfigError, Status

from ..tables.aggregate import TABLE, aggregate
from .run_dir import claim
from .schema import check_composed, refuse

log = logging.getLogger(__name__)


#: Statuses of a job that make the whole sweep exit non-zero (a breakdown is an outcome, not a fault).
FAULTS = (Status.FAILED, Status.INTERRUPTED, Status.MISSING, Status.NOT_STARTED, Status.UNREADABLE)


@dataclass
class Sweep:
    root: Path
    jobs: list[str]  # the overrides of each planned job, in job-number order


#: The sweep running in this process, if any (set by ``on_multirun_start``).
ACTIVE: list[Sweep] = []


def planned_jobs(config: DictConfig) -> list[str]:
    """The overrides of every job of the sweep, as the basic sweeper expands them
    (the experiment's ``hydra.sweeper.params`` first, then the command line)."""
    params = config.hydra.sweeper.get("params")
    params = OmegaConf.to_container(params, resolve=True) if params else {}
    arguments = [f"{k}={v}" for k, v in params.items()] + list(config.hydra.overrides.task)
    batches = BasicSweeper.split_arguments(OverridesParser.create().parse_overrides(arguments), None)
    return [" ".join(job) for batch in batches for job in batch]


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
    return True


class CheckRun(Callback):
    def on_run_start(self, config: DictConfig, **kwargs) -> None:
        """Exit 2 with one line if the run's config is refused, or if another run claimed its
        directory first (:func:`pipeline.config.run_dir.claim`); nothing is written yet."""
        overrides = OverridesParser.create().parse_overrides(list(config.hydra.overrides.hydra))
        try:
            check_composed(config, overrides, "hydra.run.dir")
            claim(Path(config.hydra.run.dir))
        except ConfigError as error:
            refuse(error)


class AggregateSweep(Callback):
    def on_multirun_start(self, config: DictConfig, **kwargs) -> None:
        ACTIVE[:] = [Sweep(Path(config.hydra.sweep.dir), planned_jobs(config))]

    def on_multirun_end(self, config: DictConfig, **kwargs) -> None:
        """Write the sweep's table; exit 1 with one line if any job failed, was interrupted or is missing."""
        sweep = ACTIVE.pop() if ACTIVE else Sweep(Path(config.hydra.sweep.dir), [])
        table = aggregate(sweep.root, planned=sweep.jobs)
        if report(table, sweep.root):
            sys.exit(1)
