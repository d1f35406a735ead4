"""The writer process (:mod:`pipeline.recording.writer`), started as early as a run can tell that it will record.

The writer takes a while to start (the interpreter, numpy, pyarrow and Rerun; ``benchmarks/recording_overhead.py``).
Started when the run opens its recording, after Hydra has composed the config
and the scene is built, it would still be starting when a short solve ends, and
the run would wait for it at its close.  So ``python -m pipeline`` calls
:func:`early` first thing, before it imports Hydra and the solver, and the
writer's start overlaps the run's own; the recording then takes that process
(:func:`take`).  Nothing is started early for a sweep (``-m``: each job opens
its own recording), for a command line with a flag (``--help``, ``--cfg``: no
run) or one that switches the recording off.  A writer that no recording takes
(the experiment's config says ``recording=off``, or the run stops first) reads
the end of its input when the run's process exits, and ends without writing
anything.

This module imports nothing heavy, so that the early start costs the run
nothing before it.
"""
from __future__ import annotations

import signal
import subprocess
import sys
from pathlib import Path

#: Signals that stop a run as Ctrl-C does: what ``timeout``, SLURM time limits and a dropped ssh session send.
#: The writer is started with them blocked.
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
#: The folder that holds the ``pipeline`` package: the writer runs from there.
ROOT = Path(__file__).resolve().parents[2]
#: Overrides that switch the recording off.
OFF = ("recording=off", "recording.level=off")

_early: subprocess.Popen | None = None


def start() -> subprocess.Popen:
    """Start ``python -m pipeline.recording.writer`` with the stop signals blocked (the child inherits the mask).

    Ctrl-C at a terminal and a batch system's SIGTERM reach every process of the
    job: the run stops, then closes the recording itself.
    """
    blocked = signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)
    try:
        return subprocess.Popen([sys.executable, "-m", "pipeline.recording.writer"], cwd=ROOT,
                                stdin=subprocess.PIPE, stdout=subprocess.PIPE)
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, blocked)


def early(argv: list[str]) -> None:
    """Start the writer now when the command line ``argv`` is one run that may record."""
    global _early
    if _early is None and not any(arg.startswith("-") or arg.lstrip("+") in OFF for arg in argv):
        _early = start()


def take() -> subprocess.Popen:
    """The writer started early if it is still waiting for its input, else a new one."""
    global _early
    process, _early = _early, None
    return process if process is not None and process.poll() is None else start()
