"""Run one experiment: composed config -> solver objects -> steps streamed to sinks -> summary.

Everything goes into the run directory ``cfg.output_dir`` (under ``@hydra.main``
it is Hydra's run directory; under the compose API the caller sets it), which
the run claims first (:func:`pipeline.config.run_dir.claim`).  The steps of the
simulation are streamed to the run's sinks (:mod:`pipeline.run.sinks`), a block of steps (a compiled
call's, :class:`stemsolver.StepBlock`) at a time: the
metrics table ``metrics.parquet`` / ``metrics.csv``, the Rerun recording
``recording.rrd`` unless ``recording.level`` is ``off``, the progress bar, and
the extremes the summary reports.  ``summary.json`` (:func:`pipeline.run.summary.summary_row`)
is written last, from the records in memory.  With ``solver.error_estimate`` or
``solver.extrapolate`` a companion run at 2 ds follows the run (:mod:`pipeline.run.estimate`),
and with ``solver.extrapolate`` the extrapolated final curve ``extrapolated.csv``.

A failure never raises out of :func:`run_experiment`: a config error, an
exception, Ctrl-C, SIGTERM or SIGHUP mid-run still closes every sink with the
steps made so far and writes a summary whose status says what happened
(``failed`` or ``interrupted``, with the reason or the signal in ``message``).
A sink that cannot write (a full disk) is given up and named in the summary's
``output_errors``; the others and the summary are still written.  A summary that
cannot be written is named in the ``output_errors`` of the row returned (the exit
code is then 1).  Stop signals
are taken between blocks of steps (raised inside a compiled kernel one would be a
SystemError; a block takes milliseconds) and held while the outputs are written (:mod:`pipeline.run.signals`).
The caller decides the exit code (:func:`pipeline.run.signals.exit_code`).
"""
from __future__ import annotations

import dataclasses
import logging
import signal
import time
from importlib.metadata import version
from pathlib import Path
from typing import Callable, Sequence

from omegaconf import DictConfig, OmegaConf

import pandas as pd

from stemsolver import ConfigError, RunSummary, Simulation, Status, StepBlock
from stemsolver.run.ladder import Ladder, run_level

from ..config.build import build
from ..config.run_dir import claim
from ..config.schema import PARAMETER_GROUPS
from .estimate import error_estimate, write_extrapolated
from .signals import Stop, held_signals, signal_name, stop_on_signals
from .ladder import LadderBar, level_of
from .sinks import Extremes, MetricsTable, ProgressBar, Sink
from .summary import flatten, summary_row
from ..tables.io import strict, write_json, write_table

log = logging.getLogger(__name__)

VERSION = version("stemgrowth")


def parameters(cfg: DictConfig) -> dict:
    """The composed parameters as dotted summary columns (``model.gamma``, ...)."""
    return flatten({group: OmegaConf.to_container(cfg[group], resolve=True) for group in PARAMETER_GROUPS})


def open_recording(out: Path, cfg: DictConfig, sim: Simulation):
    """The run's Rerun recording (a sink), or None when ``recording.level`` is ``off``."""
    rec = cfg.recording
    if rec.level == "off":
        if rec.live is not None:
            raise ConfigError("recording.live", "nothing to watch with recording.level=off", "record at level full or series")
        return None
    from ..recording.recording import RunRecording
    from ..recording.viewer import open_live

    viewer = open_live(rec.live, url=rec.url, port=rec.port, web_port=rec.web_port)
    return RunRecording(out / "recording.rrd", scene=sim.scene, effects=tuple(sorted(sim.effects)),
                        config=OmegaConf.to_container(cfg, resolve=True), version=VERSION,
                        level=rec.level, every=rec.every, viewer=viewer)


class Outputs:
    """The sinks of a run, each given up on its first error (kept in :attr:`errors`), and the
    wall time spent in each sink that writes an output (:attr:`seconds`)."""

    def __init__(self):
        self.sinks: list[Sink] = []
        self.errors: dict[str, str] = {}
        self.seconds: dict[str, float] = {}

    def add(self, sink: Sink | None) -> None:
        if sink is not None:
            self.sinks.append(sink)

    def give_up(self, output: str, error: Exception) -> None:
        """Log and keep that ``output`` failed (``error.output`` when the error names the output itself)."""
        output = getattr(error, "output", output)
        log.error("%s failed, the run goes on without it: %s", output, error)
        self.errors[output] = f"{type(error).__name__}: {error}"

    def _deliver(self, sink: Sink, method: str, *args) -> None:
        clock = time.perf_counter() if sink.output is not None else 0.0
        try:
            getattr(sink, method)(*args)
        except Exception as error:  # a full disk, a viewer gone: this output is lost, the run goes on
            self.give_up(sink.output or type(sink).__name__, error)
            self.sinks.remove(sink)
        if sink.output is not None:
            name = f"seconds_{sink.output.split('.')[0]}"
            self.seconds[name] = self.seconds.get(name, 0.0) + time.perf_counter() - clock

    def block(self, steps: StepBlock) -> None:
        """Hand a block of steps to every sink, with its metrics columns (made once for all)."""
        columns = steps.columns()
        for sink in list(self.sinks):
            self._deliver(sink, "on_block", steps, columns)

    def close(self, summary: RunSummary) -> None:
        for sink in list(self.sinks):
            self._deliver(sink, "on_close", summary)


def stream(sim: Simulation, outputs: Outputs, stop: Stop) -> RunSummary:
    """Run ``sim`` to its final time, each block of steps to every sink; a stop signal is raised between
    blocks, by ``stop`` (the run's :func:`stop_on_signals`, so that the copies of it that follow are dropped)."""
    with held_signals() as held:
        for steps in sim.blocks():
            outputs.block(steps)
            if held:
                stop.now(held[0])
    return sim.summary


def start_run(cfg: DictConfig, out: Path, scene, model, options, outputs: Outputs,
              bar: Callable[[int], Sink], clock: float) -> tuple:
    """One run of the experiment ready to stream to ``outputs``, with its recording and the progress bar
    ``bar(steps)`` added: the simulation, its kernels loaded (:meth:`~stemsolver.Simulation.prepare`), and its
    recording (or None); ``seconds_setup`` the wall time from ``clock`` (the run's start) to its first step."""
    sim = Simulation(scene, model, options)
    sim.prepare()
    log.info("%s: %d steps (ds = %g, dt = %g), effects %s, into %s", cfg.experiment, sim.n_steps, options.ds,
             options.step, ", ".join(sorted(sim.effects)), out)
    recording = None
    try:
        recording = open_recording(out, cfg, sim)
    except OSError as error:  # the recording's file cannot be made: the run goes on without it
        outputs.give_up("recording.rrd", error)
    outputs.add(recording)
    outputs.add(bar(sim.n_steps + 1))
    outputs.seconds["seconds_setup"] = time.perf_counter() - clock
    return sim, recording


def stopped(sim: Simulation | None, extremes: Extremes, status: Status, reason: str) -> RunSummary:
    """The summary of a run stopped before its end, ``reason`` naming the cause."""
    if sim is None:
        return RunSummary(status, reason, 0, float("nan"), (), {}, {})
    final = extremes.final
    where = f" after step {final.step} (t = {final.t:.6g})" if final is not None else " before step 0"
    return RunSummary(status, reason + where, 0 if final is None else final.step,
                      float("nan") if final is None else final.t, tuple(sorted(sim.effects)),
                      sim.work.phase_seconds(), sim.work.counters())


def run_experiment(cfg: DictConfig, overrides: Sequence[str] = (), progress: bool | None = None,
                   metrics: bool = True) -> dict:
    """Run the experiment ``cfg`` into ``cfg.output_dir`` and return its summary row.

    Parameters
    ----------
    cfg : a config composed from ``conf/config.yaml`` (schema ``pipeline_schema``).
    overrides : the command-line overrides, kept in the summary's ``overrides`` column.
    progress : show a progress bar (True/False), or None for a terminal only.
    metrics : write the per-step metrics table (False: a caller that keeps only the summary).

    Raises :class:`stemsolver.ConfigError` only when the run directory holds
    another run or cannot be written (nothing is written then).
    """
    clock = time.perf_counter()
    out = Path(cfg.output_dir)
    claim(out)
    head = {"experiment": cfg.experiment, "overrides": " ".join(overrides), "version": VERSION}
    outputs, extremes = Outputs(), Extremes()
    sim, recording, stop, estimate, ladder = None, None, None, {}, None
    with stop_on_signals() as stop_signals:
        try:
            stop_signals.raise_pending()  # a signal sent before the run could take it stops it here
            outputs.add(MetricsTable(out) if metrics else None)
            outputs.add(extremes)
            scene, model, options = build(cfg)
            if options.tolerance is not None:
                ladder = Ladder(scene, model, options)
                bar = LadderBar(ladder, cfg.experiment, progress)
                try:
                    while (level_options := ladder.next_options()) is not None:
                        if len(ladder.levels) < ladder.planned - 1:  # not the output: run without the sinks
                            ladder.add(run_level(scene, model, level_options, bar.on_level_block))
                            continue
                        if len(ladder.levels) >= ladder.planned:  # refined past the plan: these outputs replace
                            outputs.close(summary)
                            outputs, extremes = Outputs(), Extremes()
                            outputs.add(MetricsTable(out) if metrics else None)
                            outputs.add(extremes)
                        sim, recording = start_run(cfg, out, scene, model, level_options, outputs, bar.start, clock)
                        cpu = time.process_time()  # the level's steps, as run_level counts them
                        summary = stream(sim, outputs, stop_signals)
                        ladder.add(level_of(sim, summary, extremes.final, time.process_time() - cpu))
                finally:
                    bar.close()
                write_table(pd.DataFrame([lv.row(j) for j, lv in enumerate(ladder.levels)]), out / "levels")
                if ladder.status == "unresolved" and summary.status == Status.COMPLETED:
                    summary = dataclasses.replace(summary, status=Status.UNRESOLVED, message=ladder.reason)
            else:
                sim, recording = start_run(cfg, out, scene, model, options, outputs,
                                           lambda steps: ProgressBar(steps, cfg.experiment, progress), clock)
                summary = stream(sim, outputs, stop_signals)
            if (options.error_estimate or options.extrapolate) and summary.status == "completed":
                estimate, curve = error_estimate(scene, model, sim.options, extremes.final.P, sim.effects)
                if options.extrapolate:
                    estimate.update(write_extrapolated(curve, scene.dim, out))
        except ConfigError as error:
            summary = stopped(sim, extremes, Status.FAILED, str(error))
        except KeyboardInterrupt as interrupt:  # Interrupted, or a KeyboardInterrupt raised by a library
            stop = signal_name(interrupt)
            summary = stopped(sim, extremes, Status.INTERRUPTED, f"interrupted by {stop}")
        except Exception as error:  # a crash mid-run still leaves its partial outputs
            log.exception("run failed")
            summary = stopped(sim, extremes, Status.FAILED, f"{type(error).__name__}: {error}")
        with held_signals() as held:  # in the run's stop_on_signals: a signal it raised is not raised again
            outputs.close(summary)
            head.update({"signal": stop} if stop else {})
            head.update({"output_errors": "; ".join(f"{k}: {v}" for k, v in outputs.errors.items())}
                        if outputs.errors else {})
            seconds = {**{k.removeprefix("seconds_"): v for k, v in outputs.seconds.items()},
                       "total": time.perf_counter() - clock}
            obstacles = sim.scene.obstacles if sim is not None else ()
            row = summary_row(head, extremes.reductions(), summary, extremes.initial, extremes.final, obstacles,
                              seconds, parameters(cfg))
            row.update(strict(estimate))
            row.update(strict(ladder.summary()) if ladder is not None and ladder.levels else {})
            try:
                write_json(row, out / "summary.json")
            except OSError as error:  # the row is still returned, and the exit code says it is not on disk
                log.error("summary.json could not be written: %s", error)
                row["output_errors"] = "; ".join([*filter(None, [row.get("output_errors")]),
                                                  f"summary.json: {type(error).__name__}: {error}"])
    log.info("%s: %s after %d steps; summary %s", cfg.experiment, summary.status, summary.steps,
             "not written" if "summary.json: " in row.get("output_errors", "") else f"in {out / 'summary.json'}")
    if held and stop is None:  # a stop asked for while the outputs were written: honoured now
        signal.raise_signal(held[0])
    if recording in outputs.sinks:
        recording.linger()  # a served viewer: until Ctrl-C
    return row
