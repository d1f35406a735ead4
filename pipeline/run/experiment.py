"""Run one experiment: composed config -> solver objects -> run -> outputs.

Everything goes into the run directory ``cfg.output_dir`` (under ``@hydra.main``
it is Hydra's run directory; under the compose API the caller sets it):

``recording.rrd``
    the Rerun recording (:class:`pipeline.recording.recording.RunRecording`), unless
    ``recording.level`` is ``off``;
``metrics.parquet``, ``metrics.csv``
    one row per step, ``StepRecord.scalars()``, written as the run goes
    (:class:`pipeline.tables.io.GrowingTable`: ``metrics.partial.csv`` until the end);
``summary.json``
    one row, :func:`pipeline.run.summary.summary_row`; written last.

A failure never raises out of :func:`run_experiment`: a config error, an
exception, Ctrl-C, SIGTERM or SIGHUP mid-run still writes the steps made so far
and a summary whose status says what happened (``failed`` or ``interrupted``,
with the reason or the signal in ``message``), and closes the recording so that
it stays readable.  A recording that cannot be written (a full disk) is given up
and named in the summary's ``output_errors``; the tables and the summary are
still written.  A signal that arrives while the outputs are written is held
until they are complete.  The caller decides the exit code (:func:`exit_code`).
"""
from __future__ import annotations

import logging
import signal
import threading
import time
from contextlib import contextmanager
from importlib.metadata import version
from pathlib import Path
from typing import Sequence

from omegaconf import DictConfig, OmegaConf
from tqdm import tqdm
from tqdm.contrib.logging import logging_redirect_tqdm

from stemsolver import ConfigError, RunSummary, Simulation, Status, StepRecord

from ..config.build import build
from ..config.schema import check_writable
from .estimate import error_estimate
from ..recording.writer_start import STOP_SIGNALS
from .summary import EXTREMES, flatten, summary_row
from ..tables.io import GrowingTable, strict, write_json

log = logging.getLogger(__name__)

VERSION = version("stemgrowth")
PARAMETER_GROUPS = ("scene", "model", "solver", "recording")
EXIT_CODES = {Status.COMPLETED: 0, Status.BREAKDOWN: 0, Status.FAILED: 1}
#: Files a run writes; a directory holding one of them belongs to another run.
RUN_FILES = ("summary.json", "metrics.parquet", "metrics.csv", "metrics.partial.csv", "recording.rrd")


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
    """Stop signals are held while the outputs are written; yields the list of those that came."""
    caught: list[int] = []
    with handled_signals(lambda signum, frame: caught.append(signum)):
        yield caught


def exit_code(row: dict) -> int:
    """0 for a finished run, 1 for a failed one or a missing output, 128 + signal number when interrupted."""
    if row["status"] == Status.INTERRUPTED:
        return 128 + signal.Signals[row["signal"]]
    return max(EXIT_CODES[row["status"]], 1 if row.get("output_errors") else 0)


def check_run_dir(out: Path) -> None:
    """Refuse a run directory that holds another run's outputs, or that cannot be written."""
    used = [name for name in RUN_FILES if (out / name).exists()]
    if used:
        raise ConfigError("hydra.run.dir", f"{out} already holds a run ({used[0]})",
                          "give a new directory (hydra.run.dir=...) or leave the default")
    check_writable(out, "hydra.run.dir")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise ConfigError("hydra.run.dir", f"{out} cannot be written ({error.strerror})", "give a writable directory") from None


def parameters(cfg: DictConfig) -> dict:
    """The composed parameters as dotted summary columns (``model.gamma``, ...)."""
    return flatten({group: OmegaConf.to_container(cfg[group], resolve=True) for group in PARAMETER_GROUPS})


def open_recording(out: Path, cfg: DictConfig, sim: Simulation):
    """The run's Rerun recording, or None when ``recording.level`` is ``off``."""
    rec = cfg.recording
    if rec.level == "off":
        if rec.live is not None:
            raise ConfigError("recording.live", "nothing to watch with recording.level=off", "record at level full or series")
        return None
    from ..recording.recording import RunRecording  # starts the writer process, which imports rerun
    from ..recording.viewer import open_live

    viewer = open_live(rec.live, url=rec.url, port=rec.port, web_port=rec.web_port)
    return RunRecording(out / "recording.rrd", scene=sim.scene, effects=tuple(sorted(sim.effects)),
                        config=OmegaConf.to_container(cfg, resolve=True), version=VERSION,
                        level=rec.level, every=rec.every, viewer=viewer)


class Growth:
    """The steps of a simulation as they are made: the growing metrics table, first and last record,
    the recording, and what could not be written."""

    def __init__(self, out: Path):
        self.sim: Simulation | None = None
        self.metrics = GrowingTable(out / "metrics")
        self.recording = None
        self.initial: StepRecord | None = None
        self.final: StepRecord | None = None
        self.seconds_recording = 0.0
        self.output_errors: dict[str, str] = {}

    def _record(self, action, *args) -> None:
        """``action(*args)`` on the recording; on an error the recording is given up and the error kept."""
        if self.recording is None:
            return
        clock = time.perf_counter()
        try:
            action(*args)
        except Exception as error:
            log.error("recording.rrd could not be written, the run goes on without it: %s", error)
            self.output_errors["recording.rrd"] = f"{type(error).__name__}: {error}"
            self.recording = None
        self.seconds_recording += time.perf_counter() - clock

    def advance(self, progress: bool | None, label: str) -> RunSummary:
        """Run to the final time, logging each step; ``progress`` None: a bar on a terminal only."""
        bar = tqdm(total=self.sim.n_steps + 1, desc=label, unit="step", disable=None if progress is None else not progress)
        # a stop signal is taken between steps: raised inside a compiled kernel it would be a SystemError
        with logging_redirect_tqdm(), bar, held_signals() as held:
            for record in self.sim.steps():
                row = record.scalars()
                self.metrics.append(row)
                self.initial = self.initial or record
                self.final = record  # before the table is flushed: a signal during the write keeps them in step
                if self.metrics.full:
                    self.flush()
                if self.recording is not None:
                    self._record(self.recording.log_step, record, row)
                bar.update()
                if held:
                    raise Interrupted(held[0])
        return self.sim.summary

    def flush(self) -> None:
        """Append the buffered rows to both files of the table, a stop signal held until both are written."""
        with held_signals() as held:
            self.metrics.flush()
        if held:
            raise Interrupted(held[0])

    def stopped(self, status: Status, reason: str) -> RunSummary:
        """The summary of a run stopped before its end, ``reason`` naming the cause."""
        sim, final = self.sim, self.final
        if sim is None:
            return RunSummary(status, reason, 0, float("nan"), (), {}, {})
        where = f" after step {final.step} (t = {final.t:.6g})" if final is not None else " before step 0"
        return RunSummary(status, reason + where, 0 if final is None else final.step,
                          float("nan") if final is None else final.t, tuple(sorted(sim.effects)),
                          sim.work.phase_seconds(), sim.work.counters())

    def finish(self, summary: RunSummary):
        """Close the recording and the metrics table; the extremes' columns of the table as written."""
        if self.recording is not None:
            self._record(self.recording.close, summary)
        try:
            self.metrics.finish()
        except OSError as error:
            self.metrics.abandon()
            self.output_errors["metrics"] = f"{type(error).__name__}: {error}"
        return self.metrics.read(sorted({column for column, _ in EXTREMES.values()}))


def run_experiment(cfg: DictConfig, overrides: Sequence[str] = (), progress: bool | None = None) -> dict:
    """Run the experiment ``cfg`` into ``cfg.output_dir`` and return its summary row.

    Parameters
    ----------
    cfg : a config composed from ``conf/config.yaml`` (schema ``pipeline_schema``).
    overrides : the command-line overrides, kept in the summary's ``overrides`` column.
    progress : show a progress bar (True/False), or None for a terminal only.

    Raises :class:`stemsolver.ConfigError` only when the run directory holds
    another run or cannot be written (nothing is written then).
    """
    clock = time.perf_counter()
    out = Path(cfg.output_dir)
    check_run_dir(out)
    head = {"experiment": cfg.experiment, "overrides": " ".join(overrides), "version": VERSION}
    growth = Growth(out)
    stop, estimate = None, {}
    with stop_on_signals():
        try:
            scene, model, options = build(cfg)
            growth.sim = Simulation(scene, model, options)
            log.info("%s: %d steps, effects %s, into %s", cfg.experiment, growth.sim.n_steps,
                     ", ".join(sorted(growth.sim.effects)), out)
            growth.recording = open_recording(out, cfg, growth.sim)
            summary = growth.advance(progress, cfg.experiment)
            if options.error_estimate and summary.status == "completed":
                estimate = error_estimate(scene, model, options, growth.final.P, growth.sim.effects)
        except ConfigError as error:
            summary = growth.stopped(Status.FAILED, str(error))
        except KeyboardInterrupt as interrupt:  # Interrupted, or a KeyboardInterrupt raised by a library
            stop = getattr(interrupt, "signal", "SIGINT")
            summary = growth.stopped(Status.INTERRUPTED, f"interrupted by {stop}")
        except Exception as error:  # a crash mid-run still leaves its partial outputs
            log.exception("run failed")
            summary = growth.stopped(Status.FAILED, f"{type(error).__name__}: {error}")
    with held_signals() as held:
        metrics = growth.finish(summary)
        seconds = {"recording": growth.seconds_recording, "total": time.perf_counter() - clock}
        obstacles = growth.sim.scene.obstacles if growth.sim is not None else ()
        head.update({"signal": stop} if stop else {})
        head.update({"output_errors": "; ".join(f"{k}: {v}" for k, v in growth.output_errors.items())}
                    if growth.output_errors else {})
        row = summary_row(head, metrics, summary, growth.initial, growth.final, obstacles, seconds, parameters(cfg))
        row.update(strict(estimate))
        write_json(row, out / "summary.json")
    log.info("%s: %s after %d steps; summary in %s", cfg.experiment, summary.status, summary.steps,
             out / "summary.json")
    if held and stop is None:  # a stop asked for while the outputs were written: honoured now
        signal.raise_signal(held[0])
    if growth.recording is not None:
        growth.recording.linger()  # a served viewer: until Ctrl-C
    return row
