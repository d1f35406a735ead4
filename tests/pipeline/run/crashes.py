"""A planted fault in a run: the simulation's blocks of steps, raising once the run has streamed a given step."""
from __future__ import annotations

from stemsolver import Simulation


def crashing_after(n: int, error: Exception):
    """A replacement of ``Simulation.blocks`` that yields steps 0 to n - 1 (the block holding step n cut before
    it) and then raises ``error``, as a bug in step n would."""
    blocks = Simulation.blocks

    def crashing(self, *args):
        for steps in blocks(self, *args):
            before = int((steps.step < n).sum())
            if before < len(steps):
                if before:
                    yield steps.head(before)
                raise error
            yield steps

    return crashing
