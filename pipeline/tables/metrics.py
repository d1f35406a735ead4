"""What the pipeline derives from the metric declarations of :mod:`stemsolver.run.metrics`.

- :data:`PLOTS`: the recording's plot of each series (:mod:`pipeline.recording.writer`),
  in the order :data:`PLOT_ORDER`;
- :data:`CONTACT_ONLY`: the columns that exist only when the push-out ran;
- :data:`INTEGER_COLUMNS`: the counts, read back as integers (:mod:`pipeline.recording.replay`),
  and :data:`FLOAT_COLUMNS` the other columns, read back from a CSV table as floats
  (:func:`pipeline.tables.io.read_csv`);
- :data:`EXTREMES`: the summary columns reduced from the steps (:class:`pipeline.run.sinks.Extremes`);
- :data:`TOLERANCES`: per-column comparison tolerances of a metric and of its
  summary columns (:mod:`pipeline.tables.compare`).
"""
from __future__ import annotations

from stemsolver.run.metrics import DEFAULT_TOLERANCE, INDEX, METRICS, PLOT_ORDER

BY_NAME = {metric.name: metric for metric in METRICS}
PLOTS = {metric.name: metric.plot for metric in METRICS}
CONTACT_ONLY = frozenset(metric.name for metric in METRICS if metric.contact_only)
INTEGER_COLUMNS = tuple(metric.name for metric in METRICS if metric.integer)
FLOAT_COLUMNS = frozenset(("t",) + tuple(metric.name for metric in METRICS if not metric.integer))
#: summary column: (metrics column, reduction over the steps)
EXTREMES = {column: (metric.name, how) for metric in METRICS for column, how in metric.summary_columns().items()}
#: column: (rtol, atol), for a metric and its summary columns; ``*`` for every other column.
TOLERANCES = {**{column: metric.tolerance for metric in METRICS if metric.tolerance != DEFAULT_TOLERANCE
                 for column in (metric.name, *metric.summary_columns())},
              "*": DEFAULT_TOLERANCE}


def undeclared(columns) -> list[str]:
    """The columns of a metrics table that are neither a timeline nor declared in :data:`METRICS`."""
    return [column for column in columns if column not in INDEX and column not in BY_NAME]
