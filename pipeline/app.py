"""Run one experiment: composed config -> solver objects -> run -> outputs.

Everything goes into the run directory ``cfg.output_dir`` (under ``@hydra.main``
it is Hydra's run directory; under the compose API the caller sets it):

``recording.rrd``
    the Rerun recording (:class:`pipeline.recording.RunRecording`), unless
    ``recording.level`` is ``off``;
``metrics.parquet``, ``metrics.csv``
    one row per step, ``StepRecord.scalars()``;
``summary.json``
    one row, :func:`pipeline.summary.summary_row`; written last.

A failure never raises out of :func:`run_experiment`: a config error, an
exception or Ctrl-C mid-run still writes the steps made so far and a summary
whose status says what happened (``failed`` or ``interrupted``, with the reason
in ``message``), and closes the recording so that it stays readable.  The
caller decides the exit code (:data:`EXIT_CODES`).
"""
from __future__ import annotations

import logging
import time
from importlib.metadata import version
from pathlib import Path
from typing import Sequence

import pandas as pd
from omegaconf import DictConfig, OmegaConf
from tqdm import tqdm
from tqdm.contrib.logging import logging_redirect_tqdm

from stemsolver import ConfigError, RunSummary, Simulation, StepRecord

from .build import build
from .summary import flatten, summary_row
from .tables import write_json, write_table

log = logging.getLogger(__name__)

VERSION = version("stemgrowth")
PARAMETER_GROUPS = ("scene", "model", "solver", "recording")
EXIT_CODES = {"completed": 0, "breakdown": 0, "failed": 1, "interrupted": 130}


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
    from .recording import RunRecording  # imports rerun (~1 s): only when recording
    from .viewer import open_live

    viewer = open_live(rec.live, url=rec.url, port=rec.port, web_port=rec.web_port)
    return RunRecording(out / "recording.rrd", scene=sim.scene, effects=tuple(sorted(sim.effects)),
                        config=OmegaConf.to_container(cfg, resolve=True), version=VERSION,
                        level=rec.level, every=rec.every, viewer=viewer)


class Growth:
    """The steps of a simulation as they are made: metrics rows, first and last record."""

    def __init__(self, sim: Simulation | None):
        self.sim = sim
        self.rows: list[dict] = []
        self.initial: StepRecord | None = None
        self.final: StepRecord | None = None
        self.seconds_recording = 0.0

    def advance(self, recording, progress: bool | None, label: str) -> RunSummary:
        """Run to the final time, logging each step; ``progress`` None: a bar on a terminal only."""
        bar = tqdm(total=self.sim.n_steps + 1, desc=label, unit="step", disable=None if progress is None else not progress)
        with logging_redirect_tqdm(), bar:
            for record in self.sim.steps():
                self.rows.append(record.scalars())
                self.initial = self.initial or record
                self.final = record
                if recording is not None:
                    clock = time.perf_counter()
                    recording.log_step(record)
                    self.seconds_recording += time.perf_counter() - clock
                bar.update()
        return self.sim.summary

    def stopped(self, status: str, reason: str) -> RunSummary:
        """The summary of a run stopped before its end, ``reason`` naming the cause."""
        sim, final = self.sim, self.final
        if sim is None:
            return RunSummary(status, reason, 0, float("nan"), (), {}, {})
        where = f" after step {final.step} (t = {final.t:.6g})" if final is not None else " before step 0"
        return RunSummary(status, reason + where, 0 if final is None else final.step,
                          float("nan") if final is None else final.t, tuple(sorted(sim.effects)),
                          sim.phase_seconds(), sim.counters())


def run_experiment(cfg: DictConfig, overrides: Sequence[str] = (), progress: bool | None = None) -> dict:
    """Run the experiment ``cfg`` into ``cfg.output_dir`` and return its summary row.

    Parameters
    ----------
    cfg : a config composed from ``conf/config.yaml`` (schema ``pipeline_schema``).
    overrides : the command-line overrides, kept in the summary's ``overrides`` column.
    progress : show a progress bar (True/False), or None for a terminal only.
    """
    clock = time.perf_counter()
    out = Path(cfg.output_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "summary.json").unlink(missing_ok=True)
    head = {"experiment": cfg.experiment, "overrides": " ".join(overrides), "version": VERSION}
    growth, recording = Growth(None), None
    try:
        scene, model, options = build(cfg)
        growth.sim = Simulation(scene, model, options)
        log.info("%s: %d steps, effects %s, into %s", cfg.experiment, growth.sim.n_steps,
                 ", ".join(sorted(growth.sim.effects)), out)
        recording = open_recording(out, cfg, growth.sim)
        summary = growth.advance(recording, progress, cfg.experiment)
    except ConfigError as error:
        summary = growth.stopped("failed", str(error))
    except KeyboardInterrupt:
        summary = growth.stopped("interrupted", "KeyboardInterrupt")
    except Exception as error:  # a crash mid-run still leaves its partial outputs
        log.exception("run failed")
        summary = growth.stopped("failed", f"{type(error).__name__}: {error}")
    if recording is not None:
        recording.close(summary)
    metrics = pd.DataFrame(growth.rows)
    if growth.rows:
        write_table(metrics, out / "metrics")
    seconds = {"recording": growth.seconds_recording, "total": time.perf_counter() - clock}
    obstacles = growth.sim.scene.obstacles if growth.sim is not None else ()
    row = summary_row(head, metrics, summary, growth.initial, growth.final, obstacles, seconds, parameters(cfg))
    write_json(row, out / "summary.json")
    log.info("%s: %s after %d steps; summary in %s", cfg.experiment, summary.status, summary.steps,
             out / "summary.json")
    if recording is not None:
        recording.linger()  # a served viewer: until Ctrl-C
    return row
