"""Stop signals and exit codes of a run, in one place.

SIGINT (Ctrl-C), SIGTERM (``timeout``, a cluster's time limit) and SIGHUP (a
dropped ssh session) stop a run between two steps: :func:`stop_on_signals`
turns them into :class:`Interrupted`, which the run catches to write its
partial outputs.  While the outputs are written, :func:`held_signals` holds
them, so a second signal cannot cut a file in half; a signal held is honoured
once the outputs are complete.  :func:`exit_code` is the command's exit status
for a summary row: 0 for a finished run, 1 for a failed one or a lost output,
128 + the signal's number for an interrupted one.
"""
from __future__ import annotations

import signal
import threading
from contextlib import contextmanager

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
#: Exit code by ``stemsolver.Status`` (a str): this module imports nothing heavy, so that the command
#: can install its signal handling first thing.
EXIT_CODES = {"completed": 0, "breakdown": 0, "stopped": 0, "unresolved": 0, "failed": 1}


class Interrupted(KeyboardInterrupt):
    """Raised by a stop signal; ``signal`` is its name (``SIGTERM``)."""

    def __init__(self, signum: int):
        self.signal = signal.Signals(signum).name
        super().__init__(self.signal)


def _raise_interrupted(signum, frame):
    raise Interrupted(signum)


@contextmanager
def handled_signals(handler):
    """Install ``handler`` for :data:`STOP_SIGNALS` in this block (main thread only), then restore."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {s: signal.signal(s, handler) for s in STOP_SIGNALS}
    try:
        yield
    finally:
        for s, h in previous.items():
            signal.signal(s, h)


def stop_on_signals():
    """SIGINT, SIGTERM and SIGHUP raise :class:`Interrupted` naming the signal."""
    return handled_signals(_raise_interrupted)


@contextmanager
def held_signals():
    """Stop signals are held in this block; yields the list of those that came."""
    caught: list[int] = []
    with handled_signals(lambda signum, frame: caught.append(signum)):
        yield caught


def signal_name(interrupt: KeyboardInterrupt) -> str:
    """The signal behind ``interrupt``: an :class:`Interrupted`'s, or SIGINT for a library's KeyboardInterrupt."""
    return getattr(interrupt, "signal", "SIGINT")


def exit_code(row: dict) -> int:
    """0 for a finished run, 1 for a failed one or a missing output, 128 + signal number when interrupted."""
    if row["status"] == "interrupted":
        return 128 + signal.Signals[row["signal"]]
    return max(EXIT_CODES[row["status"]], 1 if row.get("output_errors") else 0)
