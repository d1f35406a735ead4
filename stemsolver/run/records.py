"""Plain-data records of a run: one per step, and a summary.

Nothing here knows about Hydra, Rerun or pandas; the pipeline turns these into
recordings and tables.  ``StepRecord.scalars()`` is the row of the per-step
metrics table.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

from .metrics import METRICS


class Status(StrEnum):
    """How a run ended, as its summary says it (``summary.json`` holds the value).

    The solver ends a run ``completed``, ``breakdown`` (no small push-out exists (B)),
    ``stopped`` (its stop condition held before the final time) or ``failed``; a ladder of resolutions
    (:mod:`stemsolver.run.ladder`) ``unresolved`` when its levels are not in the asymptotic range; the app adds ``interrupted`` (a stop signal) and ``failed`` for a
    config error or a crash; a sweep's table adds ``missing`` (no summary),
    ``unreadable`` (a summary that is not one JSON object) and ``not_started``.
    """

    COMPLETED = "completed"
    BREAKDOWN = "breakdown"
    STOPPED = "stopped"
    FAILED = "failed"
    UNRESOLVED = "unresolved"
    INTERRUPTED = "interrupted"
    MISSING = "missing"
    UNREADABLE = "unreadable"
    NOT_STARTED = "not_started"


#: The statuses a run of the solver ends with.
SOLVER_STATUSES = (Status.COMPLETED, Status.BREAKDOWN, Status.STOPPED, Status.FAILED)


@dataclass
class StepRecord:
    """The state after step ``step`` (step 0 is the initial stem).

    P: nodes of the grown part (n + 1, d); chi: indices of the nodes in the
    contact set chi(t) (touching an obstacle after the push-out); mu: point
    masses of mu_k at those nodes; omega: omega_k per segment; E_before,
    E_after: penetration depth (Ego) before and after the push-out; energy:
    the deformation energy (E3) of omega_k; k_drift: max | |k| - 1 |.
    """

    step: int
    t: float
    P: np.ndarray
    chi: np.ndarray
    mu: np.ndarray
    omega: np.ndarray
    E_before: float
    E_after: float
    omega_L2: float
    omega_Linf: float
    mu_mass: float
    energy: float
    pushout_iterations: int
    k_drift: float
    length: float
    seconds: dict[str, float] = field(default_factory=dict)

    @property
    def tip(self) -> np.ndarray:
        return self.P[-1]

    def scalars(self) -> dict[str, float]:
        """The row of the per-step metrics table: the timelines, then every metric of
        :data:`stemsolver.run.metrics.METRICS` that this record has."""
        row = {"step": self.step, "t": self.t}
        for metric in METRICS:
            value = metric.value(self)
            if value is not None:
                row[metric.name] = value
        return row


@dataclass
class RunSummary:
    """How a run ended, with its counters and timings.

    status: a :class:`Status`: ``completed``, ``breakdown`` (no small push-out
    exists: t, location and diagnostic in ``breakdown``), ``failed`` (``message``
    says why) or ``interrupted`` (set by the caller when it stops a run).
    """

    status: Status
    message: str
    steps: int
    t_end: float
    effects: tuple[str, ...]
    seconds: dict[str, float]
    counters: dict[str, int]
    breakdown: dict | None = None
