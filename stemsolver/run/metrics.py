"""The per-step metrics of a run, declared once: what each column of the metrics table is.

Every column of :meth:`stemsolver.run.records.StepRecord.scalars` other than the
timelines ``step`` and ``t`` is a :class:`Metric` of :data:`METRICS`, in the
table's order, and its value is taken from the record by the declaration
(:meth:`Metric.value`), and its column of a block of steps by the same declaration
(:meth:`stemsolver.run.records.StepBlock.columns`).  The pipeline derives the rest from this table
(:mod:`pipeline.tables.metrics`): the recording's plots and their order, the
summary's reductions over the steps, the comparison tolerances, the integer
columns.  Adding a metric is one entry here.
"""
from __future__ import annotations

import operator
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Callable

if TYPE_CHECKING:
    from .records import StepRecord

#: The timelines of the metrics table (the recording's ``step`` and ``t``), not metrics.
INDEX = ("step", "t")
#: The name prefix of each reduction's summary column: ``max_E_before``, ``total_mu_mass``.
REDUCTION_PREFIX = {"max": "max", "sum": "total"}
#: Tolerance of a column that declares none (geometry, outcomes, parameters; integers compare exactly).
DEFAULT_TOLERANCE = (1e-7, 1e-10)


@dataclass(frozen=True)
class Metric:
    """One column of the per-step metrics table.

    Parameters
    ----------
    name
        The column of ``StepRecord.scalars()``.
    meaning
        What it is, with the paper's label.
    unit
        Its unit (lengths in the model's unit of length, times in seconds of wall time).
    plot
        The recording's plot it is drawn in (series sharing a plot share axes).
    reductions
        Reductions over the steps that go into the summary row (``max``, ``sum``),
        as columns ``max_<name>`` / ``total_<name>``.
    tolerance
        (rtol, atol) of the column and of its summary columns in :mod:`pipeline.tables.compare`.
        The runs are deterministic (pinned versions, same inputs): the tolerances
        allow only floating-point noise from a different CPU or BLAS, amplified a
        little by the push-out's active-set choices.
    contact_only
        The column exists only when the push-out ran (effect ``contact``).
    integer
        A count: read back from a recording as an integer.
    diagnostic
        A figure of the solver's work (counts, grid size, rounding, wall times), not of the model.
    of
        The value of a record (None: the metric is absent from that record, as ``tip_z`` in the
        plane and ``seconds_pushout`` without contact); by default the record's attribute ``name``.
        It reads only the attributes a :class:`~stemsolver.run.records.StepRecord` and a
        :class:`~stemsolver.run.records.StepBlock` share, so that of a block it gives the column of the
        block's steps: a number of a record is an array of a block (``tip``: (d,) and (steps, d), hence
        ``tip[..., q]``; ``seconds``: a dict of numbers and of arrays).
    value
        This metric of a record, the value of its column in ``record.scalars()``, or of a block, its
        column in ``block.columns()``: ``of``, or the attribute ``name`` (set from them).
    """

    name: str
    meaning: str
    unit: str
    plot: str
    reductions: tuple[str, ...] = ()
    tolerance: tuple[float, float] = DEFAULT_TOLERANCE
    contact_only: bool = False
    integer: bool = False
    diagnostic: bool = False
    of: Callable[[StepRecord], float | None] | None = None
    value: Callable[[StepRecord], float | None] = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        object.__setattr__(self, "value", self.of or operator.attrgetter(self.name))

    def summary_columns(self) -> dict[str, str]:
        """``{summary column: reduction}`` of this metric."""
        return {f"{REDUCTION_PREFIX[how]}_{self.name}": how for how in self.reductions}


METRICS = (
    Metric("nodes", "nodes of the grown part P(t, [0, t])", "1", "nodes", integer=True, diagnostic=True),
    Metric("E_before", "penetration depth E (Ego) before the push-out (pig)", "length", "penetration",
           ("max",), (1e-4, 1e-12), contact_only=True),
    Metric("E_after", "penetration depth E after the push-out, O(ds^2) (ol3)", "length", "penetration",
           ("max",), (1e-4, 1e-12), contact_only=True),
    Metric("omega_L2", "||omega_k||_L2 of the push-out rotation (57), (59)", "rad length^1/2", "omega",
           ("max",), (1e-5, 1e-12), contact_only=True),
    Metric("omega_Linf", "||omega_k||_Linf of the push-out rotation (59)", "rad", "omega",
           ("max",), (1e-5, 1e-12), contact_only=True),
    Metric("mu_mass", "mass mu_k([0, t_k]) of the contact measure (410), (mubo)", "1", "mu_mass",
           ("sum", "max"), (1e-5, 1e-12), contact_only=True),
    Metric("energy", "deformation energy (E33) of omega_k", "rad^2 length", "energy",
           tolerance=(1e-5, 1e-14), contact_only=True),
    Metric("pushout_iterations", "linearise-solve-rotate rounds of the push-out", "1", "counts",
           ("max",), contact_only=True, integer=True, diagnostic=True),
    Metric("contacts", "nodes in the contact set chi(t) after the push-out", "1", "counts",
           contact_only=True, integer=True, diagnostic=True),
    Metric("k_drift", "max | |k| - 1 | over the tangents: rounding only", "1", "k_drift",
           ("max",), (0.0, 1e-12), diagnostic=True),
    Metric("length", "arc length of the grown part (PP)", "length", "length", diagnostic=True),
    Metric("tip_x", "tip P(t, t), x", "length", "tip", of=lambda r: r.tip[..., 0]),
    Metric("tip_y", "tip P(t, t), y", "length", "tip", of=lambda r: r.tip[..., 1]),
    Metric("tip_z", "tip P(t, t), z (3D only)", "length", "tip",
           of=lambda r: r.tip[..., 2] if r.tip.shape[-1] == 3 else None),
    Metric("seconds_regular", "wall time of the regular step (41) and growth (Pex)", "s", "seconds",
           diagnostic=True, of=lambda r: r.seconds.get("regular")),
    Metric("seconds_pushout", "wall time of the push-out (pig)", "s", "seconds", contact_only=True,
           diagnostic=True, of=lambda r: r.seconds.get("pushout")),
)
#: The plots of the series, in the order a viewer shows them (a plot not named here comes last).
PLOT_ORDER = ("penetration", "seconds", "omega", "nodes", "mu_mass", "energy", "counts", "k_drift", "length", "tip")
