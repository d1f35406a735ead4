"""The one-row summary of a run (``summary.json``).

The row is flat: scalars only, so that many runs stack into one table
(:mod:`pipeline.tables.aggregate`) and two tables compare column by column
(:mod:`pipeline.tables.compare`).  It holds how the run ended, the extremes over the
steps of the quantities the paper bounds -- the penetration depth E (Ego)
before and after the push-out, ||omega_k|| (57), (59), the mass of mu_k (mubo)
-- the final stem, the outcome measures of Section 7, the effects that ran,
the counters, the wall time of each phase (columns ``seconds_*``), and the
composed parameters as dotted columns (``model.gamma``, ``solver.ds``, ...).
"""
from __future__ import annotations

import json

import numpy as np

from stemsolver import RunSummary, StepRecord
from stemsolver.run.outcomes import outcome_measures

from ..tables.io import strict


def flatten(node, prefix: str = "") -> dict:
    """Dotted keys for nested mappings and lists of mappings; None values dropped.

    A list of numbers (a point, a direction) becomes its JSON text, so that
    every value is a scalar a table cell can hold.
    """
    if isinstance(node, dict):
        items = node.items()
    elif isinstance(node, list) and any(isinstance(v, (dict, list)) for v in node):
        items = enumerate(node)
    elif node is None:
        return {}
    else:
        return {prefix: json.dumps(node) if isinstance(node, list) else node}
    row = {}
    for key, value in items:
        row.update(flatten(value, f"{prefix}.{key}" if prefix else str(key)))
    return row


def final_state(initial: StepRecord, final: StepRecord, obstacles: tuple) -> dict:
    """Tip, length and the outcome measures of the last recorded stem."""
    row = {"t_end": final.t, "final_length": final.length}
    row.update({f"final_tip_{c}": float(v) for c, v in zip("xyz", final.tip)})
    row.update(outcome_measures(final.P, obstacles, initial=initial.P))
    return row


def summary_row(head: dict, extremes: dict, run: RunSummary, initial: StepRecord | None,
                final: StepRecord | None, obstacles: tuple, seconds: dict[str, float],
                parameters: dict) -> dict:
    """The summary of a run, in column order: ``head`` (experiment, overrides), status,
    ``extremes`` (the reductions of :data:`pipeline.tables.metrics.EXTREMES` over the steps,
    :class:`pipeline.run.sinks.Extremes`), final state, effects, counters, wall times, parameters.  Values that are
    undefined or infinite (an outcome measure of a stem that never reached the obstacle,
    ``model.alpha`` = inf) are None, JSON null."""
    row = dict(head)
    row.update(status=str(run.status), message=run.message, steps=run.steps)
    row.update(extremes)
    if final is not None:
        row.update(final_state(initial, final, obstacles))
    row["effects"] = ",".join(run.effects)
    row.update(flatten({"breakdown": run.breakdown}))
    row.update(run.counters)
    row.update({f"seconds_{k}": v for k, v in {**run.seconds, **seconds}.items()})
    row.update(parameters)
    return strict({k: v.item() if isinstance(v, np.generic) else v for k, v in row.items()})
