"""Hydra callback: aggregate a ``-m`` sweep when it ends.

Registered in ``conf/config.yaml`` under ``hydra.callbacks``; after the last
job (with any launcher: ``on_multirun_end`` runs in the parent process) it
writes ``runs.parquet`` and ``runs.csv`` into the sweep directory, as
``python -m pipeline.aggregate`` would.
"""
from __future__ import annotations

import logging
from pathlib import Path

from hydra.experimental.callback import Callback
from omegaconf import DictConfig

from .aggregate import TABLE, aggregate

log = logging.getLogger(__name__)


class AggregateSweep(Callback):
    def on_multirun_end(self, config: DictConfig, **kwargs) -> None:
        root = Path(config.hydra.sweep.dir)
        table = aggregate(root)
        log.info("%d runs (%s) -> %s.parquet, .csv", len(table),
                 ", ".join(f"{n} {s}" for s, n in table["status"].value_counts().items()), root / TABLE)
