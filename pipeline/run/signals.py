"""Stop signals and exit codes of a run, in one place.

SIGINT (Ctrl-C), SIGTERM (``timeout``, a cluster's time limit) and SIGHUP (a
dropped ssh session) stop a run between two steps: :func:`stop_on_signals`
turns them into :class:`Interrupted`, which the run catches to write its
partial outputs, and drops those that follow.  While a step is sent to the
outputs, and while the outputs are written, :func:`held_signals` holds them, so
a signal cannot cut a file in half; a signal held is honoured once the step or
the outputs are complete.  :func:`exit_code` is the command's exit status
for a summary row: 0 for a finished run, 1 for a failed one or a lost output,
128 + the signal's number for an interrupted one.

A sweep whose jobs run in processes of their own (``hydra/launcher=joblib``,
``submitit_local``) must not stop in its own process, where the launcher would
kill the jobs it waits for: :class:`SignalThread` takes the stop signals there
in a thread of its own, and the sweep passes them on to its jobs
(:mod:`pipeline.config.callbacks`).  While it runs, the stop signals are blocked
in the main thread, so every thread and process started meanwhile (the
launcher's workers) starts with them blocked, as the standard library's own
resource tracker does: a signal sent to a worker between two jobs (Ctrl-C
reaches every process of the terminal's process group) waits, and
:func:`handled_signals` unblocks them while a run is there to handle them.
"""
from __future__ import annotations

import _thread
import signal
import threading
import time
from contextlib import contextmanager
from typing import Callable

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
#: Exit code by ``stemsolver.Status`` (a str): this module imports nothing heavy, so that the command
#: can install its signal handling first thing.
EXIT_CODES = {"completed": 0, "breakdown": 0, "stopped": 0, "unresolved": 0, "failed": 1}


class Interrupted(KeyboardInterrupt):
    """Raised by a stop signal; ``signal`` is its name (``SIGTERM``)."""

    def __init__(self, signum: int):
        self.signal = signal.Signals(signum).name
        super().__init__(self.signal)


@contextmanager
def handled_signals(handler):
    """Install ``handler`` for :data:`STOP_SIGNALS` in this block (main thread only), and unblock them
    (a process a sweep started has them blocked, :class:`SignalThread`); then restore both."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {s: signal.signal(s, handler) for s in STOP_SIGNALS}
    mask = signal.pthread_sigmask(signal.SIG_UNBLOCK, STOP_SIGNALS)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, mask)  # a signal blocked again waits, not for the old handler
        for s, h in previous.items():
            signal.signal(s, h)


class Stop:
    """The handler of :func:`stop_on_signals`: the first stop signal raises :class:`Interrupted`; later ones
    are dropped (the run is stopping already: a second one, such as Ctrl-C reaching a sweep's job both
    from the terminal and from the sweep, must not cut its outputs short).  A signal held meanwhile
    (:func:`held_signals`) is raised with :meth:`now`, which counts as the first: the copy of it that
    arrives while the run writes its outputs is dropped too."""

    def __init__(self, pending: list[int]):
        self.taken: list[int] = []
        self.pending = pending

    def __call__(self, signum, frame) -> None:
        if not self.taken:
            self.now(signum)

    def now(self, signum: int) -> None:
        """Stop for ``signum``: raise :class:`Interrupted`."""
        self.taken.append(signum)
        raise Interrupted(signum)

    def raise_pending(self) -> None:
        """Stop for a signal that came before the block, while the stop signals were blocked (a sweep's
        job, :class:`SignalThread`): raised here, where the caller can catch it, not as the block opens."""
        if self.pending and not self.taken:
            self.now(self.pending[0])


def taken_pending() -> list[int]:
    """The stop signals pending for this thread (sent while they were blocked), taken off, in signal order."""
    if threading.current_thread() is not threading.main_thread():
        return []
    return [s for s in sorted(signal.sigpending() & set(STOP_SIGNALS)) if signal.sigtimedwait([s], 0) is not None]


@contextmanager
def stop_on_signals():
    """Stop signals raise :class:`Interrupted` in this block, the first one only (:class:`Stop`, yielded);
    one that was pending when it opened is kept for :meth:`Stop.raise_pending`."""
    stop = Stop(taken_pending())
    with handled_signals(stop):
        yield stop


@contextmanager
def held_signals():
    """Stop signals are held in this block; yields the list of those that came."""
    caught: list[int] = []
    with handled_signals(lambda signum, frame: caught.append(signum)):
        yield caught


class SignalThread:
    """The stop signals of this process taken by a thread, which calls ``on_stop(signum)`` for each.

    From :meth:`start` to :meth:`stop` the stop signals are blocked in the main
    thread (and so in every thread and process started meanwhile) and waited for
    by the thread; one delivered all the same (to a thread a library started
    before, with them unblocked) is taken by the main thread's handler, which does
    the same.  ``grace`` seconds after the first one, if :meth:`stop` has not
    come, that signal is raised in the main thread as :class:`Interrupted`: the
    wait for what ``on_stop`` asked for is bounded.  :attr:`caught` lists the
    signals taken.
    """

    POLL_SECONDS = 0.1

    def __init__(self, on_stop: Callable[[int], None], grace: float):
        self.on_stop, self.grace = on_stop, grace
        self.caught: list[int] = []
        self._done = threading.Event()
        self._expired = False
        self._thread = threading.Thread(target=self._wait, name="stop-signals", daemon=True)
        self._mask: set | None = None
        self._handlers: dict = {}

    def start(self) -> None:
        """Take the stop signals (from the main thread)."""
        self._handlers = {s: signal.signal(s, self._handle) for s in STOP_SIGNALS}
        self._mask = signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)
        self._thread.start()

    def stop(self) -> None:
        """End the thread, unblock the stop signals and restore their handlers (from the main thread)."""
        self._done.set()
        self._thread.join()
        signal.pthread_sigmask(signal.SIG_SETMASK, self._mask)
        for s, h in self._handlers.items():
            signal.signal(s, h)

    def _take(self, signum: int) -> None:
        self.caught.append(signum)
        self.on_stop(signum)

    def _handle(self, signum, frame) -> None:
        if self._expired:
            raise Interrupted(signum)
        self._take(signum)

    def _wait(self) -> None:
        deadline = None
        while not self._done.is_set():
            info = signal.sigtimedwait(STOP_SIGNALS, self.POLL_SECONDS)
            if info is not None:
                deadline = deadline or time.monotonic() + self.grace
                self._take(info.si_signo)
            elif deadline is None and self.caught:
                deadline = time.monotonic() + self.grace
            elif deadline is not None and time.monotonic() > deadline:
                self._expired = True
                _thread.interrupt_main(self.caught[0])  # the main thread's handler raises Interrupted
                return


def signal_name(interrupt: KeyboardInterrupt) -> str:
    """The signal behind ``interrupt``: an :class:`Interrupted`'s, or SIGINT for a library's KeyboardInterrupt."""
    return getattr(interrupt, "signal", "SIGINT")


def exit_code(row: dict) -> int:
    """0 for a finished run, 1 for a failed one or a missing output, 128 + signal number when interrupted."""
    if row["status"] == "interrupted":
        return 128 + signal.Signals[row["signal"]]
    return max(EXIT_CODES[row["status"]], 1 if row.get("output_errors") else 0)
