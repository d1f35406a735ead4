"""The one place that uses a private API of Hydra (hydra-core 1.3.8).

A sweep stopped by a signal still writes its table with a row for every
planned job (:mod:`pipeline.config.callbacks`), so the product needs the jobs a
``-m`` command line expands into, in Hydra's order.  Hydra has no public call
for that: its basic sweeper's ``split_arguments`` is the expansion it runs
itself.  ``tests/pipeline/config/test_hydra_internals.py`` fails when the pinned
Hydra changes it.
"""
from __future__ import annotations

from typing import Sequence

from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
from hydra.core.override_parser.overrides_parser import OverridesParser


def sweep_jobs(arguments: Sequence[str]) -> list[str]:
    """The overrides of every job of a sweep of ``arguments``, in job-number order, as the basic sweeper
    expands them (one batch: ``max_batch_size`` None)."""
    batches = BasicSweeper.split_arguments(OverridesParser.create().parse_overrides(list(arguments)), None)
    return [" ".join(job) for batch in batches for job in batch]
