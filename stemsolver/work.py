"""The work a run has done: its counters and its wall time, kept in one place.

The parts of a step update one :class:`Work`: the solver counts the QP solves
of the push-out (pig) and times the two phases of a step (``regular``: the
regular step (41) with growth (Pex); ``pushout``), the growth field counts the
points where grad psi of (PSD2) was evaluated and times gravity and clinging,
and the distance field counts the exact distance evaluations per obstacle (the
broad phase skips far ones).  ``counters()`` and ``phase_seconds()`` are the
columns of the run's summary.
"""
from __future__ import annotations

import numpy as np

PHASES = ("regular", "pushout")
TIMED_EFFECTS = ("gravity", "clinging")


class Work:
    """Counters and seconds of a run with ``effects`` among ``obstacles`` obstacles."""

    def __init__(self, effects: frozenset[str], obstacles: int):
        self.effects = effects
        self.qp_solves = 0
        self.psi_evaluations = 0
        self.distance_evaluations = np.zeros(obstacles, dtype=np.int64)
        self.seconds = dict.fromkeys(PHASES, 0.0)
        self.effect_seconds = dict.fromkeys(TIMED_EFFECTS, 0.0)

    def counters(self) -> dict[str, int]:
        """QP solves, grad psi evaluations, distance evaluations per obstacle and their sum."""
        counters = {"qp_solves": self.qp_solves, "psi_evaluations": self.psi_evaluations}
        counters.update({f"distance_evaluations_{i}": int(c) for i, c in enumerate(self.distance_evaluations)})
        counters["distance_evaluations"] = int(self.distance_evaluations.sum())
        return counters

    def phase_seconds(self) -> dict[str, float]:
        """Wall time of each phase (``regular``, ``pushout``) and of each effect that ran.

        ``gravity`` and ``clinging`` (with its distance queries) are parts of the regular
        phase; ``contact`` is the push-out; elongation has no phase of its own (it enters
        the segment lengths (PP) that every phase uses).
        """
        seconds = dict(self.seconds)
        seconds.update({effect: sec for effect, sec in self.effect_seconds.items() if effect in self.effects})
        if "contact" in self.effects:
            seconds["contact"] = self.seconds["pushout"]
        return seconds
