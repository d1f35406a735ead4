"""Hydra callback: aggregate a ``-m`` sweep when it ends.

Registered in ``conf/config.yaml`` under ``hydra.callbacks``; after the last
job (with any launcher: ``on_multirun_end`` runs in the parent process) it
writes ``runs.parquet`` and ``runs.csv`` into the sweep directory, as
``python -m pipeline.aggregate`` would, and makes the sweep exit 1 when a job
did not finish (its row says why; the other jobs' results are all kept).
"""
from __future__ import annotations

import logging
import sys
from pathlib import Path

from hydra.experimental.callback import Callback
from omegaconf import DictConfig

from .aggregate import TABLE, aggregate

log = logging.getLogger(__name__)


#: Statuses of a job that make the whole sweep exit non-zero (a breakdown is an outcome, not a fault).
FAULTS = ("failed", "interrupted", "missing")


class AggregateSweep(Callback):
    def on_multirun_end(self, config: DictConfig, **kwargs) -> None:
        """Write the sweep's table; exit 1 with one line if any job failed, was interrupted or is missing."""
        root = Path(config.hydra.sweep.dir)
        table = aggregate(root)
        log.info("%d runs (%s) -> %s.parquet, .csv", len(table),
                 ", ".join(f"{n} {s}" for s, n in table["status"].value_counts().items()), root / TABLE)
        faulty = table[table["status"].isin(FAULTS)]
        if len(faulty):
            print(f"sweep: {len(faulty)} of {len(table)} runs did not finish ({', '.join(sorted(set(faulty['status'])))}); "
                  f"the others' results are in {root / TABLE}.csv", file=sys.stderr)
            sys.exit(1)
