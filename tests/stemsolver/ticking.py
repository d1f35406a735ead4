"""A clock for tests of the solver's timings: sums of whole seconds are exact."""
from __future__ import annotations


class Clock:
    """``time.perf_counter`` that advances by one second at each reading (patched in as a module's ``time``)."""

    def __init__(self):
        self.now = 1000.0

    def perf_counter(self):
        self.now += 1.0
        return self.now
