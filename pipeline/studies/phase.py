"""Phase maps: ``python -m pipeline.studies phase [--map NAME ...] [options]``.

A phase map runs one experiment over a grid of two parameters and classifies
each cell's outcome with the measures of :mod:`stemsolver.run.outcomes`:

``gamma_delta0``, ``gamma_beta``
    Simulation 2 (the experiment ``two_obstacles``) over gamma and delta0 (clinging
    distance) or beta (stiffness exponent).  Outcome ``curls_0`` (the vine curls
    around the small disc), ``curls_1`` (the large one) or ``neither``.
``simulation1_centre``
    Simulation 1 (the experiment ``simulation1_left``) over the disc centre (cx, cy).
    Outcome ``<side>_<turn>``: the side on which the stem passes the disc
    (``pass_side_0``) and the direction of its turn (the sign of ``pass_turn_0``);
    the paper's centres give ``right_ccw`` (1.2, 1.5) and ``left_cw`` (1.25, 1.5).

A cell that does not complete has its status as outcome (``breakdown``,
``failed``: a disc that meets the initial stem).  Each grid is ``np.linspace``
with the point nearest each of the paper's values moved onto it, so the paper's
line (delta0 = 0.05, beta = 2) is a row of every Simulation 2 map.

The study, per map, at fixed resolutions:

1. the whole grid at each ds of ``--ds`` (0.02, 0.01), the finest with
   ``solver.error_estimate=true`` (:mod:`pipeline.run.estimate`; ``--no-estimate``: without);
2. at ``--refine`` (0.005) the *boundary cells*: those of the finest map with a
   4-neighbour of another outcome, or whose outcome changed with ds;
3. with refinement, on the paper's line of the Simulation 2 maps, each edge of an
   outcome window in gamma bisected to ``--edge-width`` (0.01) at every resolution.

Or at a tolerance (``--tolerance TOL``, instead of ``--ds`` and ``--refine``): the
whole grid once, every cell with ``solver.tolerance=TOL``, its own ladder of
resolutions (:mod:`stemsolver.run.ladder`; ``solver.scheme=auto`` unless an
override names the scheme), and the window edges of the paper's line bisected
at the tolerance too.

A cell is *unresolved* when its outcome changes between the resolutions it was
computed at, when the estimated tip error exceeds the margin of its
clinging decision (|tip_distance_i - near|, :data:`stemsolver.run.outcomes.NEAR`),
or, at a tolerance, when its ladder ends ``unresolved`` (:func:`unresolved`).

The runs go through :mod:`pipeline.studies.batch` as a Hydra multirun of ``--parts``
jobs under ``--launcher`` (``joblib``: one job per core here; ``slurm`` or
``submitit_local``: one job per ``--cells-per-job`` cells); off a terminal a
progress line comes every :data:`PROGRESS_SECONDS`.  Every cell's summary is
kept in ``--runs`` (``OUT/cells`` with ``--out``, else ``outputs/phase/cells/``)
under the digest of its composed config, and verified when it is read back
(:func:`pipeline.studies.batch.verified`): an interrupted study started again
computes only the missing cells, an entry that does not match its cell is
recomputed and counted (``--fresh`` recomputes all), and maps that share cells
(the paper's line is in both Simulation 2 maps) compute them once.  A stop
signal ends the study with exit status 128 + its number.  Before any run, the
command is checked: an empty axis or more cells than a memory bound (from the
axes alone, before any list), a parameter the config does not have, or a plan
estimated above ``--max-minutes`` of CPU time (:meth:`Plan.cpu_estimate`; at a tolerance, its most)
without ``--force`` stops with one line and exit status 2.

Outputs in ``--out`` (``benchmarks/phase/``): ``<map>.csv``/``.parquet`` (one
row per cell: the parameters, ``outcome`` at the finest full resolution, the
outcome at every ds, ``changed``, ``boundary``, ``unresolved``, the windings and
tip distances, the error estimate; at a tolerance the ladder's status, ds and dt
chosen, estimate, observed order and CPU seconds), ``<map>_ds0_02.csv``/``.parquet``
(every resolution's own table; ``<map>_tol0_01`` at a tolerance), ``<map>.png``,
``windows.csv`` (the bisected edges), ``cost.csv`` (cells and CPU time per map and
resolution) and ``phase.md`` (all of it).
"""
from __future__ import annotations

import argparse
import math
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Callable, Sequence

import numpy as np
import pandas as pd
from omegaconf import OmegaConf
from tqdm import tqdm

from stemsolver import ConfigError
from stemsolver.run.ladder import Ladder
from stemsolver.run.outcomes import NEAR

from ..run.signals import signal_name, stop_on_signals
from .batch import cell_ids, compose_base, run_cells, verified
from ..config.build import build
from ..tables.format import markdown
from ..tables.io import read_json, write_json, write_table

#: The share of a map's cells assumed next to a boundary when a plan's cost is estimated.
BOUNDARY_SHARE = 0.3
#: The CPU time of a cell with the error estimate against one without (``benchmarks/phase_costs.py``).
ESTIMATE_FACTOR = 1.35
#: CPU seconds a batch job pays before its first cell: a process, the imports, the numba cache, the
#: composition (``benchmarks/phase_costs.py``, *process*).
JOB_SECONDS = 2.7
#: Bisection runs a plan's estimate assumes per level of a map with a paper line: three window edges.
EDGES = 3
#: Memory a cell of a plan takes (its values and id, its store entry read back, its rows in the map's
#: tables); a plan is refused when its cells would take more than MEMORY_SHARE of the machine's memory.
CELL_BYTES = 16 * 1024
MEMORY_SHARE = 0.5
#: Seconds between two progress lines when no progress bar is drawn (the output is not a terminal).
PROGRESS_SECONDS = 10.0
#: Seconds the batch jobs get to stop after a stop signal before they are killed.
STOP_SECONDS = 30.0
#: The resolutions of the whole grid and of the boundary cells when neither ``--ds`` nor ``--refine`` is given.
GRID_DS, REFINE_DS = (0.02, 0.01), 0.005
#: The summary's columns a map's table keeps per cell (those a run writes: the ladder's at a tolerance).
OUTCOME_COLUMNS = ("status", "winding_0", "tip_distance_0", "winding_1", "tip_distance_1", "pass_side_0",
                   "pass_turn_0", "error_curve", "error_tip", "error_companion", "ladder_status", "ladder_reason",
                   "ladder_scheme", "ds_chosen", "dt_chosen", "levels", "estimate_curve", "observed_order",
                   "cpu_s_ladder", "steps", "cpu_seconds")
#: The statuses of a cell whose final curve gives its outcome: a completed run, and a ladder whose finest
#: level completed without the tolerance being met (the outcome is that level's; the cell is unresolved).
CURVE_STATUSES = ("completed", "unresolved")


@dataclass(frozen=True)
class Axis:
    """One parameter of a map: ``n`` values from ``lo`` to ``hi``, the nearest moved onto each of ``paper``."""

    key: str
    lo: float
    hi: float
    n: int
    paper: tuple[float, ...] = ()
    label: str = ""

    def values(self) -> np.ndarray:
        v = np.linspace(self.lo, self.hi, self.n)
        for p in self.paper:
            v[np.argmin(abs(v - p))] = p
        return v.round(12)

    def check(self) -> None:
        """Refuse an empty range, before any value is made."""
        if not (self.n >= 2 and self.hi > self.lo or self.n == 1 and self.hi == self.lo):
            raise ConfigError(self.key, f"the range {self.lo:g}:{self.hi:g}:{self.n} is empty",
                              "give LO:HI:N with HI > LO and N >= 2, or V:V:1 for a line")


def s2_outcome(table: pd.DataFrame) -> pd.Series:
    """``curls_0`` / ``curls_1`` / ``neither``, or the status of a run that did not complete."""
    curls = table[["curls_0", "curls_1"]].fillna(False).astype(bool)
    return pd.Series(np.select([~table.status.isin(CURVE_STATUSES), curls.curls_0, curls.curls_1],
                               [table.status, "curls_0", "curls_1"], "neither"), index=table.index)


def s1_outcome(table: pd.DataFrame) -> pd.Series:
    """``<pass side>_<turn>`` (``ccw``: pass_turn_0 > 0, a left turn), or the status."""
    turn = np.where(table.pass_turn_0.astype(float) > 0, "ccw", "cw")
    return pd.Series(np.where(~table.status.isin(CURVE_STATUSES), table.status,
                              table.pass_side_0.astype(str) + "_" + turn),
                     index=table.index)


def clinging_margin(table: pd.DataFrame) -> pd.Series:
    """How far the tip is from changing the clinging decision: min_i |tip_distance_i - near|."""
    return (table[["tip_distance_0", "tip_distance_1"]].astype(float) - NEAR).abs().min(axis=1)


@dataclass(frozen=True)
class PhaseMap:
    """A map: the experiment, its two axes (x, y), the paper's cases, how a cell's outcome is read, and
    the measured CPU seconds per solver step of its cells at some ds (``step_seconds``: (ds, seconds),
    ``benchmarks/phase/cost.csv``: cpu_s / (cells x steps), without the error estimate; (gamma, beta) at
    ds 0.02 from the quick look's cells since the least-distance program updates its factor,
    ``benchmarks/quick_look.py``)."""

    name: str
    overrides: tuple[str, ...]
    axes: tuple[Axis, Axis]
    cases: tuple[tuple[str, float, float], ...]  # (label, x, y)
    outcome: Callable[[pd.DataFrame], pd.Series]
    margin: Callable[[pd.DataFrame], pd.Series] | None = None
    line: float | None = None  # the y of the paper's line, bisected in x
    step_seconds: tuple[tuple[float, float], ...] = ()

    def size(self) -> int:
        """The number of cells, from the axes alone."""
        return self.axes[0].n * self.axes[1].n

    def seconds_per_step(self, ds: float) -> float:
        """CPU seconds per step of a cell at ``ds``: the measured figures interpolated (and extrapolated)
        linearly in log ds - log seconds."""
        d, s = (np.log([point[i] for point in sorted(self.step_seconds)]) for i in (0, 1))
        if len(d) == 1:
            return float(np.exp(s[0]))
        i = int(np.clip(np.searchsorted(d, np.log(ds)), 1, len(d) - 1))
        slope = (s[i] - s[i - 1]) / (d[i] - d[i - 1])
        return float(np.exp(s[i - 1] + slope * (np.log(ds) - d[i - 1])))

    def cells(self) -> list[dict]:
        """Every cell as {key: value}, y slowest."""
        x, y = (a.values() for a in self.axes)
        return [{self.axes[0].key: float(a), self.axes[1].key: float(b)} for b in y for a in x]


GAMMA = Axis("model.gamma", 2.0, 10.0, 41, (3.0, 4.0, 7.0), "gamma (clinging strength)")
PAPER_GAMMA = (("gamma 3", 3.0), ("gamma 4", 4.0), ("gamma 7", 7.0))
MAPS = {m.name: m for m in (
    PhaseMap("gamma_delta0", ("+experiment=two_obstacles",),
             (GAMMA, Axis("model.delta0", 0.01, 0.2, 25, (0.05,), "delta0 (clinging distance)")),
             tuple((label, g, 0.05) for label, g in PAPER_GAMMA), s2_outcome, clinging_margin, 0.05,
             ((0.02, 3.1e-4), (0.01, 3.6e-4), (0.005, 4.8e-4))),
    PhaseMap("gamma_beta", ("+experiment=two_obstacles",),
             (GAMMA, Axis("model.beta", 0.5, 4.0, 25, (2.0,), "beta (stiffness exponent)")),
             tuple((label, g, 2.0) for label, g in PAPER_GAMMA), s2_outcome, clinging_margin, 2.0,
             ((0.02, 3.1e-4), (0.01, 1.6e-3), (0.005, 2.0e-3))),
    PhaseMap("simulation1_centre", ("+experiment=simulation1_left",),
             (Axis("scene.obstacles.0.center.0", 1.0, 1.5, 21, (1.2, 1.25), "disc centre x"),
              Axis("scene.obstacles.0.center.1", 1.4, 1.9, 21, (1.5,), "disc centre y")),
             (("(1.2, 1.5)", 1.2, 1.5), ("(1.25, 1.5)", 1.25, 1.5)), s1_outcome,
             step_seconds=((0.02, 3.2e-4), (0.01, 2.6e-4), (0.005, 3.1e-4))),
)}


def parse_axis(text: str) -> tuple[str, float, float, int]:
    """``KEY=LO:HI:N`` -> (key, lo, hi, n)."""
    key, _, spec = text.partition("=")
    parts = spec.split(":")
    try:
        lo, hi, n = float(parts[0]), float(parts[1]), int(parts[2])
    except (IndexError, ValueError):
        raise ConfigError(key or text, f"{text!r} is not KEY=LO:HI:N", "give e.g. model.gamma=2:10:41") from None
    return key, lo, hi, n


def with_axes(phase_map: PhaseMap, axes: Sequence[str]) -> PhaseMap:
    """The map with each axis given as ``KEY=LO:HI:N`` replacing the one of the same key, else the
    first, then the second; the paper's values and cases stay while the keys do."""
    current = list(phase_map.axes)
    for i, text in enumerate(axes):
        key, lo, hi, n = parse_axis(text)
        at = next((j for j, a in enumerate(current) if a.key == key), i)
        if at > 1:
            raise ConfigError("--axis", "a map has two axes", "give at most two --axis")
        kept = current[at] if current[at].key == key else Axis(key, lo, hi, n, label=key)
        current[at] = replace(kept, lo=lo, hi=hi, n=n, paper=tuple(p for p in kept.paper if lo <= p <= hi))
    same = [a.key for a in current] == [a.key for a in phase_map.axes]
    return replace(phase_map, axes=tuple(current), cases=phase_map.cases if same else (),
                   line=phase_map.line if same else None)


@dataclass(frozen=True, order=True)
class Resolution:
    """How a stage of a map resolves its cells: every cell at the arc-length step ``size`` (``key`` ``ds``),
    or every cell by its own ladder of resolutions meeting the tolerance ``size`` on its final curve (``key``
    ``tolerance``: ``solver.tolerance``, :mod:`stemsolver.run.ladder`).  Ordered by size: the finer first."""

    size: float
    key: str = "ds"

    @property
    def name(self) -> str:
        """``ds0.02``, ``tol0.01``: the suffix of the stage's outcome column and of its table."""
        return f"{'ds' if self.key == 'ds' else 'tol'}{self.size:g}"

    @property
    def label(self) -> str:
        """``ds=0.02``, ``tolerance=0.01``: the stage in the log and in a picture."""
        return f"{self.key}={self.size:g}"

    def override(self) -> str:
        """The solver setting of the stage: ``solver.ds=0.02`` or ``solver.tolerance=0.01``."""
        return f"solver.{self.key}={self.size!r}"


@dataclass
class Plan:
    """A map at the resolutions of the study (``grid``: of the whole grid; ``refine``: of its boundary
    cells, or None), and where the cells' summaries are kept."""

    phase_map: PhaseMap
    grid: tuple[Resolution, ...]
    refine: Resolution | None
    store: Path
    extra: tuple[str, ...] = ()
    estimate: bool = True
    base: dict = field(default_factory=dict)

    @property
    def at_tolerance(self) -> bool:
        """Whether the cells meet a tolerance, each by its own ladder, rather than run at fixed ds."""
        return self.grid[0].key == "tolerance"

    def estimated(self, resolution: Resolution) -> bool:
        """Whether the cells at ``resolution`` run the error estimate's companion: at the finest ds of the
        grid, unless ``--no-estimate`` (at a tolerance the ladder's own estimate is the cell's)."""
        return self.estimate and resolution.key == "ds" and resolution == min(self.grid)

    def overrides(self, resolution: Resolution) -> list[str]:
        """The overrides of every cell at ``resolution``: at a tolerance with ``solver.scheme=auto`` unless
        an override of the study names the scheme."""
        scheme = self.at_tolerance and not any(o.lstrip("+").startswith("solver.scheme=") for o in self.extra)
        return [*self.phase_map.overrides, resolution.override(),
                f"solver.error_estimate={str(self.estimated(resolution)).lower()}",
                *(["solver.scheme=auto"] if scheme else []), *self.extra]

    def check_size(self, memory: float) -> None:
        """Refuse an empty axis, or more cells than ``memory`` bytes hold, from the axes alone (no list)."""
        for axis in self.phase_map.axes:
            axis.check()
        cells = self.phase_map.size()
        if cells * CELL_BYTES > memory:
            raise ConfigError("--axis", f"the plan has {cells} cells, {cells * CELL_BYTES / 2 ** 30:.3g} GiB at "
                              f"{CELL_BYTES // 1024} KiB a cell, above the memory bound of {memory / 2 ** 30:.3g} GiB "
                              f"({MEMORY_SHARE:.0%} of this machine's memory)", "give fewer cells (a smaller N)")

    def check(self) -> None:
        """Refuse a key the config does not have, and a tolerance the ladder cannot plan, before any run."""
        cfg = compose_base(self.overrides(min(self.grid)))
        for axis in self.phase_map.axes:
            if OmegaConf.select(cfg, axis.key, default="<missing>") == "<missing>":
                raise ConfigError(axis.key, "is not a parameter of this experiment",
                                  "give a config key such as model.gamma, model.beta, solver.T")
        scene, model, options = build(cfg)
        self.base = {"t0": scene.stem.birth_time(model.alpha), "T": options.T}
        if self.at_tolerance:
            prediction = Ladder(scene, model, options).prediction
            self.base["ladder_s"] = (prediction.cpu_s, prediction.cpu_s_longest)

    def bisecting(self, width: float) -> bool:
        """Whether the window edges of the paper's line are bisected: with refinement or at a tolerance."""
        return bool((self.refine or self.at_tolerance) and width and self.phase_map.line is not None)

    def cell_seconds(self, resolution: Resolution) -> tuple[float, float]:
        """Estimated CPU seconds of one cell at ``resolution``, the fewest and the most: at a ds both steps x
        the map's measured seconds per step; at a tolerance the ladder's prediction for the map's experiment
        from the accuracy study's costs (:class:`stemsolver.run.ladder.Prediction`), its planned levels
        (``cpu_s``) and the longest ladder (``cpu_s_longest``: the finer levels it may add)."""
        if resolution.key == "tolerance":
            return self.base["ladder_s"]
        steps = math.ceil((self.base["T"] - self.base["t0"]) / resolution.size)
        return (steps * self.phase_map.seconds_per_step(resolution.size),) * 2

    def cpu_estimate(self, jobs: Callable[[int], int], width: float) -> tuple[float, float]:
        """Estimated CPU seconds of the whole plan, the fewest and the most: per stage, cells x
        :meth:`cell_seconds` (x ESTIMATE_FACTOR with the error estimate) + jobs x JOB_SECONDS; the boundary
        cells a share BOUNDARY_SHARE of the map; EDGES bisections to ``width`` per resolution on a paper line."""
        n, x = self.phase_map.size(), self.phase_map.axes[0]
        stages = [(r, n, ESTIMATE_FACTOR if self.estimated(r) else 1.0, jobs(n)) for r in self.grid]
        if self.refine:
            boundary = math.ceil(n * BOUNDARY_SHARE)
            stages.append((self.refine, boundary, 1.0, jobs(boundary)))
        bracket = (x.hi - x.lo) / max(x.n - 1, 1)  # the bracket of an edge before its bisection
        if self.bisecting(width) and bracket > width:
            runs = EDGES * math.ceil(math.log2(bracket / width))
            stages += [(r, runs, 1.0, 0) for r in (*self.grid, *([self.refine] if self.refine else []))]
        return tuple(sum(cells * self.cell_seconds(r)[i] * factor + count * JOB_SECONDS
                         for r, cells, factor, count in stages) for i in (0, 1))


@dataclass
class Runner:
    """Runs cells through :mod:`pipeline.studies.batch` as a Hydra multirun, with a progress bar over the cells."""

    store: Path
    launcher: str = "joblib"
    parts: int | None = None
    cells_per_job: int = 50
    hydra: tuple[str, ...] = ()
    fresh: bool = False
    inline: int = 4  # fewer cells than this run in this process (the bisection): no job start-up
    recomputed: int = 0  # entries of the store that did not match their cell, run again

    def job_count(self, cells: int) -> int:
        if self.parts:
            return self.parts
        if self.launcher == "joblib":
            return min(len(os.sched_getaffinity(0)), cells)
        if self.launcher == "basic":
            return 1
        return max(1, math.ceil(cells / self.cells_per_job))

    def __call__(self, overrides: Sequence[str], values: Sequence[dict], label: str) -> pd.DataFrame:
        """The summaries of the cells ``values`` under ``overrides``, running those without a verified
        entry in the store (:func:`pipeline.studies.batch.verified`); an entry that does not match its
        cell is run again and counted in :attr:`recomputed`."""
        cells = [{"id": i, "values": v} for i, v in zip(cell_ids(overrides, values), values)]
        paths = [self.store / f"{c['id']}.json" for c in cells]
        todo = []
        for cell, path in zip(cells, paths):
            if self.fresh or not verified(path):
                if path.exists() and not self.fresh:
                    self.recomputed += 1
                path.unlink(missing_ok=True)
                todo.append(cell)
        if len(todo) >= self.inline:
            self.launch(list(overrides), todo, label)
        elif todo:
            Progress(label, len(todo), 0, shown=bar_drawn())
            run_cells(overrides, todo, self.store)
        return pd.DataFrame([read_json(path) for path in paths])

    def launch(self, overrides: list[str], todo: list[dict], label: str) -> None:
        jobs = self.job_count(len(todo))
        stage = self.store.parent / "jobs" / f"{time.strftime('%Y%m%d-%H%M%S')}-{os.getpid()}"
        stage.mkdir(parents=True)
        write_json({"overrides": overrides, "cells": todo, "store": str(self.store.resolve())}, stage / "spec.json")
        command = [sys.executable, "-m", "pipeline.studies.batch", "-m", f"spec={(stage / 'spec.json').resolve()}",
                   f"parts={jobs}", f"part={','.join(map(str, range(jobs)))}", f"hydra/launcher={self.launcher}",
                   f"hydra.sweep.dir={stage.resolve()}", *(["hydra.launcher.n_jobs=" + str(jobs)]
                                                           if self.launcher == "joblib" else []), *self.hydra]
        paths = [self.store / f"{c['id']}.json" for c in todo]
        bar = tqdm(total=len(todo), desc=label, unit="cell", disable=not bar_drawn())
        progress = Progress(label, len(todo), jobs, shown=bar_drawn())
        with open(stage / "batch.out", "w") as out, bar:
            proc = subprocess.Popen(command, stdout=out, stderr=subprocess.STDOUT,
                                    env={**os.environ, "CI": "1", "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"})
            try:
                while proc.poll() is None:
                    time.sleep(0.5)
                    finished = sum(p.exists() for p in paths)
                    bar.update(finished - bar.n)
                    progress(finished)
            except KeyboardInterrupt:
                proc.send_signal(signal.SIGINT)
                try:
                    proc.wait(timeout=STOP_SECONDS)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait()
                raise
            bar.update(sum(p.exists() for p in paths) - bar.n)
        if proc.returncode:
            raise RuntimeError(f"{label}: the batch jobs exited with {proc.returncode} (log: {stage / 'batch.out'})")


def bar_drawn() -> bool:
    """Whether a progress bar is drawn: on a terminal, unless ``CI`` is set."""
    return sys.stderr.isatty() and not os.environ.get("CI")


class Progress:
    """A line on stderr at the start of a stage (``jobs`` batch jobs, or 0: in this process) and every
    :data:`PROGRESS_SECONDS` after it, when no progress bar is drawn (``shown`` false: the output is not
    a terminal, or ``CI`` is set)."""

    def __init__(self, label: str, total: int, jobs: int, shown: bool):
        self.label, self.total, self.shown = label, total, shown
        self.start = self.last = time.monotonic()
        self.say(f"{total} cells in {jobs} job{'s' * (jobs != 1)}" if jobs else f"{total} cells in this process")

    def say(self, text: str) -> None:
        if not self.shown:
            print(f"phase: {self.label}: {text}", file=sys.stderr, flush=True)

    def __call__(self, finished: int) -> None:
        now = time.monotonic()
        if now - self.last >= PROGRESS_SECONDS:
            self.last = now
            self.say(f"{finished}/{self.total} cells, {now - self.start:.0f} s")


def map_table(phase_map: PhaseMap, summaries: pd.DataFrame, values: Sequence[dict]) -> pd.DataFrame:
    """One row per cell: the parameters, ``outcome``, the outcome measures and the error estimate."""
    table = pd.DataFrame(values).reset_index(drop=True)
    rows = summaries.reset_index(drop=True).reindex(columns=[*OUTCOME_COLUMNS, "curls_0", "curls_1"])
    table["outcome"] = phase_map.outcome(rows)
    for column in OUTCOME_COLUMNS:
        if rows[column].notna().any():
            table[column] = rows[column]
    if phase_map.margin is not None:
        table["decision_margin"] = phase_map.margin(rows)
    return table


def grid_index(phase_map: PhaseMap, table: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    """The (row, column) of each cell of a table in the map's grid."""
    (kx, ky), (x, y) = (a.key for a in phase_map.axes), (a.values() for a in phase_map.axes)
    return np.searchsorted(y, table[ky].round(12)), np.searchsorted(x, table[kx].round(12))


def boundary_cells(phase_map: PhaseMap, table: pd.DataFrame) -> np.ndarray:
    """Cells with a 4-neighbour of another outcome (the table in grid order)."""
    grid = table.outcome.to_numpy().reshape(len(phase_map.axes[1].values()), len(phase_map.axes[0].values()))
    edge = np.zeros(grid.shape, bool)
    across, along = grid[1:, :] != grid[:-1, :], grid[:, 1:] != grid[:, :-1]
    edge[1:, :] |= across
    edge[:-1, :] |= across
    edge[:, 1:] |= along
    edge[:, :-1] |= along
    return edge.ravel()


def unresolved(table: pd.DataFrame) -> pd.Series:
    """Whether each cell of a map's table is unresolved: its outcome changes between the resolutions it was
    computed at (``changed``), its estimated tip error exceeds the margin of its clinging decision, or its
    ladder ended ``unresolved`` (``ladder_status``, at a tolerance: the outcome changed between the levels,
    their observed order was not that of the asymptotic range, or the estimate stayed above the tolerance)."""
    def column(name: str, missing) -> pd.Series:
        return table.get(name, pd.Series(missing, index=table.index))
    estimate, margin = column("error_tip", np.nan).astype(float), column("decision_margin", np.inf).astype(float)
    return table.changed | (estimate > margin) | (column("ladder_status", "") == "unresolved")


def resolution_table(phase_map: PhaseMap, tables: dict[Resolution, pd.DataFrame],
                     boundary: np.ndarray) -> pd.DataFrame:
    """The map at its finest full resolution with the outcome at every resolution (``outcome_ds0.02``, ...),
    ``changed``, ``boundary``, ``unresolved``."""
    full = [r for r in tables if len(tables[r]) == len(boundary)]
    main = tables[min(full)].copy()
    keys = [a.key for a in phase_map.axes]
    outcomes = pd.DataFrame({r: main[keys].merge(t[[*keys, "outcome"]], on=keys, how="left").outcome
                             for r, t in tables.items()})
    for r in outcomes:
        main[f"outcome_{r.name}"] = outcomes[r]
    main["boundary"] = boundary
    main["changed"] = outcomes.nunique(axis=1) > 1
    main["unresolved"] = unresolved(main)
    return main


def bisect_edges(phase_map: PhaseMap, row: pd.DataFrame, run: Callable, overrides: list[str],
                 width: float) -> list[dict]:
    """Each change of outcome along a row (increasing x) bisected in x to a bracket of ``width``."""
    kx, ky = (a.key for a in phase_map.axes)
    row = row.sort_values(kx)
    x, outcome = row[kx].to_numpy(), row.outcome.to_numpy()
    edges = []
    for j in np.flatnonzero(outcome[1:] != outcome[:-1]):
        lo, hi, below, above = x[j], x[j + 1], outcome[j], outcome[j + 1]
        while hi - lo > width * (1 + 1e-9):
            mid = float(round(0.5 * (lo + hi), 12))
            got = phase_map.outcome(run(overrides, [{kx: mid, ky: phase_map.line}], f"bisect {mid:g}")).iloc[0]
            lo, hi = (mid, hi) if got == below else (lo, mid)
            if got not in (below, above):  # a third outcome inside the bracket: follow the side it replaces
                above = got
        edges.append({"below": below, "above": above, "lo": lo, "hi": hi, "edge": 0.5 * (lo + hi)})
    return edges


def shares(table: pd.DataFrame) -> str:
    return ", ".join(f"{k} {v:.1%}" for k, v in table.outcome.value_counts(normalize=True).items())


def cell_edges(v: np.ndarray) -> np.ndarray:
    """The edges of the cells centred on the grid values ``v`` (a single value: a band 5% of it wide)."""
    if len(v) == 1:
        return v[0] + np.array([-0.5, 0.5]) * (0.05 * abs(v[0]) or 1.0)
    middle = 0.5 * (v[1:] + v[:-1])
    return np.concatenate(([2 * v[0] - middle[0]], middle, [2 * v[-1] - middle[-1]]))


def plot(phase_map: PhaseMap, tables: dict[Resolution, pd.DataFrame], final: pd.DataFrame, path: Path) -> None:
    """One panel per resolution of the whole grid and, with several resolutions, one of the finest outcome per
    cell (unresolved cells dotted), paper cases marked."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    (ax_x, ax_y), (x, y) = phase_map.axes, (a.values() for a in phase_map.axes)
    labels = sorted(set().union(*(set(t.outcome) for t in tables.values())))
    colours = ListedColormap(plt.get_cmap("tab10").colors[:len(labels)])
    finest = final.outcome.copy()
    for r in sorted(tables, reverse=True):
        finest = final[f"outcome_{r.name}"].fillna(finest)
    panels = [*((r.label, final[f"outcome_{r.name}"]) for r in sorted(tables, reverse=True)
                if final[f"outcome_{r.name}"].notna().all()),
              *([("finest per cell (boundary cells refined)", finest)] if len(tables) > 1 else [])]
    fig, axes = plt.subplots(1, len(panels), figsize=(5.0 * len(panels), 4.6), squeeze=False, sharey=True)
    for ax, (title, outcome) in zip(axes[0], panels):
        rows, cols = grid_index(phase_map, final)
        grid = np.full((len(y), len(x)), np.nan)
        grid[rows, cols] = [labels.index(o) for o in outcome]
        ax.pcolormesh(cell_edges(x), cell_edges(y), grid, cmap=colours, vmin=-0.5, vmax=len(labels) - 0.5)
        ax.set(title=title, xlabel=ax_x.label or ax_x.key)
        for label, cx, cy in phase_map.cases:
            ax.plot(cx, cy, "k*", ms=11, mec="white")
            ax.annotate(label, (cx, cy), textcoords="offset points", xytext=(4, 6 if label == phase_map.cases[0][0]
                                                                         else -12), fontsize=8)
    unresolved = final[final.unresolved]
    axes[0][-1].plot(unresolved[ax_x.key], unresolved[ax_y.key], "k.", ms=3, label="unresolved")
    axes[0][0].set_ylabel(ax_y.label or ax_y.key)
    axes[0][-1].legend(handles=[Patch(color=colours(i), label=l) for i, l in enumerate(labels)]
                       + ([axes[0][-1].lines[-1]] if len(unresolved) else []), fontsize=8, loc="upper right")
    fig.suptitle(f"{phase_map.name}: {len(final)} cells")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def study_map(plan: Plan, run: Runner, out: Path, width: float, log=print) -> tuple[pd.DataFrame, list, list, int]:
    """Compute one map at every resolution, refine its boundary cells, bisect its paper line to ``width``;
    write its files."""
    phase_map, values = plan.phase_map, plan.phase_map.cells()
    tables, costs, windows = {}, [], []
    recomputed = run.recomputed

    def stage(resolution: Resolution, cells: list[dict], label: str) -> None:
        summaries = run(plan.overrides(resolution), cells, f"{phase_map.name} {label}")
        tables[resolution] = map_table(phase_map, summaries, cells)
        costs.append({"map": phase_map.name, resolution.key: resolution.size, "cells": len(cells),
                      "error_estimate": plan.estimated(resolution), "cpu_s": tables[resolution].cpu_seconds.sum()})

    for resolution in sorted(plan.grid, reverse=True):
        stage(resolution, values, resolution.label)
        log(f"{phase_map.name} {resolution.label}: {shares(tables[resolution])}; {costs[-1]['cpu_s']:.0f} CPU s",
            flush=True)
    edge = boundary_cells(phase_map, tables[min(plan.grid)])
    changed = resolution_table(phase_map, tables, edge).changed.to_numpy()
    if plan.refine:
        stage(plan.refine, [v for v, e in zip(values, edge | changed) if e], f"{plan.refine.label} (boundary)")
    final = resolution_table(phase_map, tables, edge)
    for resolution, table in tables.items():
        write_table(table, out / f"{phase_map.name}_{resolution.name}".replace(".", "_"))
    write_table(final, out / phase_map.name)
    plot(phase_map, tables, final, out / f"{phase_map.name}.png")
    if plan.bisecting(width):
        ky = phase_map.axes[1].key
        for resolution, table in sorted(tables.items(), reverse=True):
            row = table[np.isclose(table[ky], phase_map.line)]
            for e in bisect_edges(phase_map, row, run, plan.overrides(resolution), width):
                windows.append({"map": phase_map.name, resolution.key: resolution.size, **e})
    if run.recomputed > recomputed:
        log(f"{phase_map.name}: {run.recomputed - recomputed} entries of the cell store did not match their cell "
            "(config digest or content) and were recomputed", flush=True)
    return final, costs, windows, run.recomputed - recomputed


def report(finals: dict[str, pd.DataFrame], costs: pd.DataFrame, windows: pd.DataFrame,
           recomputed: dict[str, int]) -> str:
    """The page ``phase.md``: per map the outcome shares at each resolution, the share changing with ds, the
    ds the cells' ladders chose (at a tolerance), the store entries recomputed, costs; the windows."""
    lines = ["# Phase maps\n"]
    for name, final in finals.items():
        lines.append(f"## {name}: {len(final)} cells\n")
        for c in (c for c in final if c.startswith(("outcome_ds", "outcome_tol"))):
            computed = final[c].dropna()
            lines.append(f"- {c[8:]}: {len(computed)} cells; " + ", ".join(
                f"{k} {v:.1%}" for k, v in computed.value_counts(normalize=True).items()))
        if "ladder_status" in final:
            chosen = final.ds_chosen.value_counts().sort_index(ascending=False)
            lines.append("- the cells' ladders chose ds " + ", ".join(f"{ds:g} ({n} cells)" for ds, n in chosen.items())
                         + f"; ladders unresolved: {(final.ladder_status == 'unresolved').sum()}")
        lines.append(f"- boundary cells {final.boundary.mean():.1%}; outcome changes with ds in "
                     f"{final.changed.mean():.1%} of all cells; unresolved {final.unresolved.mean():.1%}")
        lines.append(f"- entries of the cell store that did not match their cell, recomputed: {recomputed[name]}\n")
    lines.append("## Cost (process CPU time of the runs)\n\n" + markdown(costs))
    if len(windows):
        digits = {c: windows[c].map("{:.3f}".format) for c in ("lo", "hi", "edge")}
        lines.append("## Window edges in gamma on the paper's line (delta0 0.05, beta 2)\n\n"
                     + markdown(windows.assign(**digits)))
    return "\n".join(lines)


def estimate_text(seconds: tuple[float, float], cores: int) -> str:
    """``about 5.2 CPU minutes (2.6 minutes on 2 cores)``, seconds below a minute, from the fewest and the
    most CPU seconds: a range when they differ (``about 16 CPU s to 1.6 CPU minutes (8 s to 47 s on 2 cores)``)."""
    def span(x: float, unit: str) -> str:
        return f"{x / 60:.1f} {unit}minutes" if x >= 60 else f"{x:.0f} {unit}s"

    def bounds(scale: float, unit: str) -> str:
        low, high = (span(x / scale, unit) for x in seconds)
        return low if low == high else f"{low} to {high}"
    return f"about {bounds(1, 'CPU ')} ({bounds(cores, '')} on {cores} core{'s' * (cores != 1)})"


def machine_memory() -> float:
    """The machine's physical memory in bytes."""
    return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))


def resolutions(ds: Sequence[float] | None, refine: float | None, tolerance: float | None,
                overrides: Sequence[str]) -> tuple[tuple[Resolution, ...], Resolution | None]:
    """The resolutions of the whole grid and of the boundary cells (or None) from ``--ds``, ``--refine`` and
    ``--tolerance`` (None: not given); a tolerance excludes the other two and ``solver.tolerance``."""
    if any(o.lstrip("+~").startswith("solver.tolerance") for o in overrides):
        raise ConfigError("solver.tolerance", "is set for every cell of a map by --tolerance", "give --tolerance TOL")
    if tolerance is None:
        refine = REFINE_DS if refine is None else refine
        return tuple(Resolution(d) for d in ds or GRID_DS), Resolution(refine) if refine else None
    if ds is not None or refine is not None:
        raise ConfigError("--tolerance", "excludes --ds and --refine (each cell finds its own resolution)",
                          "give either --tolerance or --ds/--refine")
    return (Resolution(tolerance, "tolerance"),), None


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m pipeline.studies phase", description=(
        "Phase maps: an experiment over a grid of two parameters, each cell classified by its outcome, at "
        "several resolutions or at a tolerance; the boundary cells refined, the window edges of the paper's "
        "line bisected."))
    parser.add_argument("--map", nargs="+", choices=list(MAPS), default=list(MAPS), dest="maps",
                        help="the maps (default: all)")
    parser.add_argument("--ds", nargs="+", type=float,
                        help=f"resolutions of the whole grid (default: {' '.join(map(str, GRID_DS))})")
    parser.add_argument("--refine", type=float, help="resolution of the boundary cells; 0: none, and no bisection "
                                                     f"(default: {REFINE_DS})")
    parser.add_argument("--tolerance", type=float, metavar="TOL",
                        help="instead of --ds and --refine: every cell runs with solver.tolerance=TOL, its own ladder "
                             "of resolutions (solver.scheme=auto unless an override names the scheme); the window "
                             "edges are bisected at it too (default: none)")
    parser.add_argument("--axis", action="append", default=[], metavar="KEY=LO:HI:N", help="replace an axis")
    parser.add_argument("--edge-width", type=float, default=0.01,
                        help="bisection width of the window edges in gamma on the paper's line; 0: none "
                             "(default: %(default)s)")
    parser.add_argument("--out", type=Path, default=None, help="where the tables go (default: benchmarks/phase)")
    parser.add_argument("--runs", type=Path, default=None,
                        help="the store of cell summaries (default: OUT/cells with --out, else outputs/phase/cells)")
    parser.add_argument("--launcher", default="joblib", help="joblib, basic, submitit_local, slurm (default: %(default)s)")
    parser.add_argument("--parts", type=int, help="jobs per stage (default: one per core; slurm: cells / --cells-per-job)")
    parser.add_argument("--cells-per-job", type=int, default=50,
                        help="cells per job of a cluster launcher (default: %(default)s)")
    parser.add_argument("--estimate", action=argparse.BooleanOptionalAction, default=True,
                        help="solver.error_estimate=true at the finest ds of the grid; at a tolerance the "
                             "ladder's estimate is the cell's (default: on)")
    parser.add_argument("--max-minutes", type=float, default=60.0,
                        help="CPU minutes a plan may take without --force (default: %(default)s)")
    parser.add_argument("--force", action="store_true", help="run a plan above --max-minutes")
    parser.add_argument("--fresh", action="store_true", help="recompute cells already in the store")
    parser.add_argument("overrides", nargs="*", help="config overrides for every cell (solver.T=5) and launcher "
                                                     "settings (hydra.launcher.partition=NAME)")
    args = parser.parse_args(argv)
    out = args.out or Path("benchmarks/phase")
    store = args.runs or (args.out / "cells" if args.out else Path("outputs/phase/cells"))
    hydra = tuple(o for o in args.overrides if o.lstrip("+~").startswith("hydra."))
    extra = tuple(o for o in args.overrides if o not in hydra)
    run = Runner(store, args.launcher, args.parts, args.cells_per_job, hydra, args.fresh)
    try:
        grid, refine = resolutions(args.ds, args.refine, args.tolerance, extra)
        plans = [Plan(with_axes(MAPS[name], args.axis), grid, refine, store, extra, args.estimate)
                 for name in args.maps]
        for plan in plans:
            plan.check_size(MEMORY_SHARE * machine_memory())
        for plan in plans:
            plan.check()
        seconds = tuple(map(sum, zip(*(plan.cpu_estimate(run.job_count, args.edge_width) for plan in plans))))
        cores = run.job_count(max(plan.phase_map.size() for plan in plans))
        if seconds[1] > 60 * args.max_minutes and not args.force:
            raise ConfigError("--max-minutes", f"the plan takes {estimate_text(seconds, cores)}, "
                              f"above the limit of {args.max_minutes:g} CPU minutes",
                              "give --force, a coarser grid or a larger --max-minutes")
    except ConfigError as error:
        print(f"phase: {error}", file=sys.stderr)
        return 2
    print(f"phase: {', '.join(args.maps)}, {estimate_text(seconds, cores)}; "
          f"cell summaries in {store}", flush=True)
    out.mkdir(parents=True, exist_ok=True)
    finals, costs, windows, recomputed = {}, [], [], {}
    try:
        with stop_on_signals() as stop:  # SIGTERM and SIGHUP too: the batch jobs are stopped, not orphaned
            stop.raise_pending()
            for plan in plans:
                name = plan.phase_map.name
                finals[name], c, w, recomputed[name] = study_map(plan, run, out, args.edge_width)
                costs += c
                windows += w
    except KeyboardInterrupt as stop:
        print("phase: interrupted; run the same command again to resume", file=sys.stderr)
        return 128 + signal.Signals[signal_name(stop)]
    except RuntimeError as error:
        print(f"phase: {error}", file=sys.stderr)
        return 1
    costs, windows = pd.DataFrame(costs), pd.DataFrame(windows)
    write_table(costs, out / "cost", formats=(".csv",))
    if len(windows):
        write_table(windows, out / "windows", formats=(".csv",))
    page = report(finals, costs, windows, recomputed)
    (out / "phase.md").write_text(page)
    print(page)
    return 0
