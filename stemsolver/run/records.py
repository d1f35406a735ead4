"""Plain-data records of a run: one per step, the steps of a block as columns, and a summary.

Nothing here knows about Hydra, Rerun or pandas; the pipeline turns these into
recordings and tables.  ``StepRecord.scalars()`` is the row of the per-step
metrics table, ``StepBlock.columns()`` the same rows of a block of steps as
columns (the numbers of its records' rows, with no record made).
"""
from __future__ import annotations

import dataclasses
import functools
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

    @property
    def nodes(self) -> int:
        """The nodes of the grown part."""
        return len(self.P)

    @property
    def contacts(self) -> int:
        """The nodes in the contact set chi(t)."""
        return len(self.chi)

    def scalars(self) -> dict[str, float]:
        """The row of the per-step metrics table: the timelines, then every metric of
        :data:`stemsolver.run.metrics.METRICS` that this record has (an int for a count, else a float)."""
        row = {"step": self.step, "t": self.t}
        for metric in METRICS:
            value = metric.value(self)
            if value is not None:
                row[metric.name] = int(value) if metric.integer else float(value)
        return row


#: The fields of a :class:`StepRecord` but its ``seconds``, in order; those that are arrays of the step.
RECORD_FIELDS = tuple(f.name for f in dataclasses.fields(StepRecord) if f.name != "seconds")
ARRAY_FIELDS = ("P", "chi", "mu", "omega")


@dataclass
class StepBlock:
    """Consecutive steps of a run as columns: for each step, the figures of its
    :class:`StepRecord` (arrays, one entry a step; ``tip`` (count, d), ``seconds`` an array per phase timed,
    none for the initial stem), and the arrays of its state (lists: P, chi, mu, omega).  Its records are made
    only when asked for (:meth:`record`, :meth:`records`); its metrics rows are :meth:`columns`.
    """

    step: np.ndarray
    t: np.ndarray
    P: list[np.ndarray]
    chi: list[np.ndarray]
    mu: list[np.ndarray]
    omega: list[np.ndarray]
    E_before: np.ndarray
    E_after: np.ndarray
    omega_L2: np.ndarray
    omega_Linf: np.ndarray
    mu_mass: np.ndarray
    energy: np.ndarray
    pushout_iterations: np.ndarray
    k_drift: np.ndarray
    length: np.ndarray
    nodes: np.ndarray
    contacts: np.ndarray
    tip: np.ndarray
    seconds: dict[str, np.ndarray] = field(default_factory=dict)

    @classmethod
    def of(cls, records: list[StepRecord]) -> StepBlock:
        """The block of the given records, in order (each with the same phases timed)."""
        figures = {f.name: np.array([getattr(record, f.name) for record in records]) for f in dataclasses.fields(cls)
                   if f.name not in ARRAY_FIELDS + ("seconds",)}
        return cls(**{name: [getattr(record, name) for record in records] for name in ARRAY_FIELDS},
                   seconds={phase: np.array([r.seconds[phase] for r in records]) for phase in records[0].seconds},
                   **figures)

    def __len__(self) -> int:
        return len(self.step)

    @functools.cached_property
    def _fields(self) -> list[list]:
        """The fields of the block's records (but ``seconds``), in :class:`StepRecord`'s order: a list each, of
        Python numbers (``tolist``) or of the arrays of the steps."""
        return [getattr(self, name) if name in ARRAY_FIELDS else getattr(self, name).tolist()
                for name in RECORD_FIELDS]

    def record(self, i: int) -> StepRecord:
        """The record of the block's step i (from 0; -1 the last)."""
        return StepRecord(*(values[i] for values in self._fields),
                          {phase: float(values[i]) for phase, values in self.seconds.items()})

    def records(self) -> list[StepRecord]:
        """The records of the block's steps, in order."""
        phases = tuple(self.seconds)
        seconds = ([dict(zip(phases, times)) for times in zip(*(self.seconds[phase].tolist() for phase in phases))]
                   if phases else [{} for _ in range(len(self))])
        return [StepRecord(*fields) for fields in zip(*self._fields, seconds)]

    def head(self, count: int) -> StepBlock:
        """The block of the first ``count`` steps."""
        return dataclasses.replace(self, **{f.name: getattr(self, f.name)[:count] for f in dataclasses.fields(self)
                                            if f.name != "seconds"},
                                   seconds={phase: values[:count] for phase, values in self.seconds.items()})

    def columns(self) -> dict[str, np.ndarray]:
        """The rows of the per-step metrics table of the block's steps, as columns: the timelines, then every
        metric of :data:`stemsolver.run.metrics.METRICS` that the block's records have, each entry the number
        of its record's :meth:`StepRecord.scalars` (int64 for a count, else float64)."""
        columns = {"step": self.step, "t": self.t}
        for metric in METRICS:
            values = metric.value(self)
            if values is not None:
                columns[metric.name] = np.asarray(values, dtype=np.int64 if metric.integer else np.float64)
        return columns


def joined(parts: list[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """The columns of consecutive blocks (:meth:`StepBlock.columns`), each joined block after block, in the
    order the columns first appear: NaN in the rows of a block without the column (which makes a count
    column float)."""
    sizes = [len(next(iter(part.values()))) for part in parts]
    names = dict.fromkeys(name for part in parts for name in part)
    return {name: np.concatenate([part[name] if name in part else np.full(size, np.nan)
                                  for part, size in zip(parts, sizes)]) for name in names}


def divided(parts: list[dict], rows: int) -> tuple[list[dict], list[dict]]:
    """Consecutive parts of a table (each a dict of columns of one length: arrays or lists) cut after their
    first ``rows`` rows: the parts of those rows and the parts of the rest."""
    head, tail, left = [], [], rows
    for part in parts:
        size = len(next(iter(part.values())))
        if left >= size:
            head.append(part)
        elif left <= 0:
            tail.append(part)
        else:
            head.append({column: values[:left] for column, values in part.items()})
            tail.append({column: values[left:] for column, values in part.items()})
        left -= size
    return head, tail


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
