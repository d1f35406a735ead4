"""The per-step metrics, declared once: what each column of the metrics table is.

Every column of ``StepRecord.scalars()`` other than the timelines ``step`` and
``t`` is a :class:`Metric` of :data:`METRICS`, in the table's order.  The rest
of the pipeline derives what it needs from this table:

- :data:`PLOTS`: the recording's plot of each series (:mod:`pipeline.recording.recording`);
- :data:`CONTACT_ONLY`: the columns that exist only when the push-out ran;
- :data:`INTEGER_COLUMNS`: the counts, read back as integers (:mod:`pipeline.recording.replay`);
- :data:`EXTREMES`: the summary columns reduced from the steps (:mod:`pipeline.run.summary`);
- :data:`TOLERANCES`: per-column comparison tolerances of a metric and of its
  summary columns (:mod:`pipeline.tables.compare`).

So adding a metric is one line here (and its value in ``StepRecord.scalars()``).
"""
from __future__ import annotations

from dataclasses import dataclass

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
    """

    name: str
    meaning: str
    unit: str
    plot: str
    reductions: tuple[str, ...] = ()
    tolerance: tuple[float, float] = DEFAULT_TOLERANCE
    contact_only: bool = False
    integer: bool = False

    def summary_columns(self) -> dict[str, str]:
        """``{summary column: reduction}`` of this metric."""
        return {f"{REDUCTION_PREFIX[how]}_{self.name}": how for how in self.reductions}


METRICS = (
    Metric("nodes", "nodes of the grown part P(t, [0, t])", "1", "nodes", integer=True),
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
           ("max",), contact_only=True, integer=True),
    Metric("contacts", "nodes in the contact set chi(t) after the push-out", "1", "counts",
           contact_only=True, integer=True),
    Metric("k_drift", "max | |k| - 1 | over the tangents: rounding only", "1", "k_drift",
           ("max",), (0.0, 1e-12)),
    Metric("length", "arc length of the grown part (PP)", "length", "length"),
    Metric("tip_x", "tip P(t, t), x", "length", "tip"),
    Metric("tip_y", "tip P(t, t), y", "length", "tip"),
    Metric("tip_z", "tip P(t, t), z (3D only)", "length", "tip"),
    Metric("seconds_regular", "wall time of the regular step (41) and growth (Pex)", "s", "seconds"),
    Metric("seconds_pushout", "wall time of the push-out (pig)", "s", "seconds", contact_only=True),
)

BY_NAME = {metric.name: metric for metric in METRICS}
PLOTS = {metric.name: metric.plot for metric in METRICS}
CONTACT_ONLY = frozenset(metric.name for metric in METRICS if metric.contact_only)
INTEGER_COLUMNS = tuple(metric.name for metric in METRICS if metric.integer)
#: summary column: (metrics column, reduction over the steps)
EXTREMES = {column: (metric.name, how) for metric in METRICS for column, how in metric.summary_columns().items()}
#: column: (rtol, atol), for a metric and its summary columns; ``*`` for every other column.
TOLERANCES = {**{column: metric.tolerance for metric in METRICS if metric.tolerance != DEFAULT_TOLERANCE
                 for column in (metric.name, *metric.summary_columns())},
              "*": DEFAULT_TOLERANCE}


def undeclared(columns) -> list[str]:
    """The columns of a metrics table that are neither a timeline nor declared in :data:`METRICS`."""
    return [column for column in columns if column not in INDEX and column not in BY_NAME]
