"""Small scenes and runs for the recording tests, and writing a run into a recording."""
from __future__ import annotations

from pathlib import Path

from stemsolver import Scene, SolverOptions, StepBlock, StepRecord, StraightStem
from stemsolver.problem.paper import simulation2

#: The paper's Simulation 2 (gamma = 7) at a coarse grid: about 60 steps, most of them in contact.
TWO_DISCS, VINE = simulation2(7.0)
COARSE = SolverOptions(ds=0.05, T=3.0)
FREE = Scene(StraightStem(0.1, (0.0, 1.0)))

CONFIG = {"experiment": "two_obstacles", "model": {"beta": 2.0, "gamma": 7.0, "clinging": True},
          "scene": {"obstacles": [{"shape": "disc", "center": [0.1, 1.5], "radius": 0.5}]},
          "solver": {"ds": 0.05, "dt": None}}


def blocks_of(records: list[StepRecord], size: int = 16) -> list[StepBlock]:
    """Records in blocks as a run streams them: step 0 alone, then ``size`` steps a block."""
    return [StepBlock.of(records[:1])] + [StepBlock.of(records[i:i + size]) for i in range(1, len(records), size)]


def write_recording(path: Path, scene: Scene, run, *, config=None, **options) -> Path:
    """Stream a finished run's records into a recording at ``path``, in blocks as the app does."""
    from pipeline.recording.recording import RunRecording

    recording = RunRecording(path, scene=scene, effects=run.summary.effects, config=config or {},
                             version="0.1.0", **options)
    for steps in blocks_of(run.records):
        recording.on_block(steps)
    recording.on_close(run.summary)
    return path
