"""Overhead of the Rerun recording at each level against a run without recording.

    python benchmarks/recording_overhead.py [--repeat 3]

The paper's Simulation 2 (``+experiment=two_obstacles``, gamma = 7, ds = 0.01,
T = 8) is run in this process as the app runs it (each step's metrics row, and
the recording when there is one), without recording and with the levels
``full`` every step, ``full`` every 5th step (the default) and ``series``; the cases take
turns, ``--repeat`` times, and the medians go into the ``## Recording overhead``
section of ``benchmarks/RESULTS.md``.  Besides the wall time of the run the
table gives the CPU time of the process (Rerun encodes and writes in threads of
its own) and the time spent inside the recording's calls (``RunRecording``,
``log_step`` and ``close``): on a shared machine they are steadier than the
difference of two wall times.
"""
from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from datetime import datetime, timezone
from importlib.metadata import version
from pathlib import Path

from omegaconf import OmegaConf

from pipeline.build import build
from pipeline.recording import RunRecording
from pipeline.reference import compose_config
from stemsolver import Simulation

from results import append_row, machine

OVERRIDES = ["+experiment=two_obstacles", "solver.ds=0.01", "solver.T=8"]
#: (label, level, every); level None is the run without recording.
CASES = (("none", None, 1), ("full/1", "full", 1), ("full/5", "full", 5), ("series", "series", 1))
SECTION = "## Recording overhead"
INTRO = ("The paper's Simulation 2 (`two_obstacles`, gamma = 7, ds = 0.01, T = 8, 790 steps, scheme midpoint) run as the app "
         "runs it, without recording and with each recording level (`benchmarks/recording_overhead.py`), median "
         "of 3 interleaved repeats. *s*: wall time of the run in seconds, with its ratio to the run without "
         "recording; *CPU*: CPU time of the process (all threads, Rerun's encoder and writer included) as a "
         "ratio to the run without recording; *own*: time inside `RunRecording` calls as a share of the run "
         "without recording; *size*: the `.rrd` file; *load before*: the 1-minute load average when the "
         "benchmark started (the machine may be shared).\n\n")
HEADER = ("| date | command | machine | none s | full every 1 s | full every 5 s | series s | CPU: full/1, full/5, "
          "series | own: full/1, full/5, series | size MB: full/1, full/5, series | load before |\n"
          "|---|---|---|---|---|---|---|---|---|---|---|\n")


def run_once(level: str | None, every: int, folder: Path) -> tuple[float, float, float, float]:
    """One run: wall seconds, CPU seconds of the process (all threads), seconds inside the
    recording's calls, size of the recording in MB."""
    cfg = compose_config(OVERRIDES, folder)
    scene, model, options = build(cfg)
    sim = Simulation(scene, model, options)
    path = folder / f"{level}-{every}.rrd"
    rows, own = [], 0.0
    clock, cpu = time.perf_counter(), time.process_time()
    recording = None
    if level is not None:
        recording = RunRecording(path, scene=scene, effects=tuple(sorted(sim.effects)),
                                 config=OmegaConf.to_container(cfg, resolve=True), version=version("stemgrowth"),
                                 level=level, every=every)
        own += time.perf_counter() - clock
    for record in sim.steps():
        rows.append(record.scalars())
        if recording is not None:
            start = time.perf_counter()
            recording.log_step(record)
            own += time.perf_counter() - start
    if recording is not None:
        start = time.perf_counter()
        recording.close(sim.summary)
        own += time.perf_counter() - start
    wall, cpu = time.perf_counter() - clock, time.process_time() - cpu
    assert sim.summary.status == "completed", sim.summary
    return wall, cpu, own, path.stat().st_size / 1e6 if recording is not None else 0.0






def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    load = os.getloadavg()[0]
    times = {label: [] for label, _, _ in CASES}
    with tempfile.TemporaryDirectory() as scratch:
        for _ in range(args.repeat):
            for label, level, every in CASES:
                times[label].append(run_once(level, every, Path(scratch)))
    wall, cpu, own, size = ({label: statistics.median(t[i] for t in runs) for label, runs in times.items()}
                            for i in range(4))
    base = wall["none"]
    levels = [label for label, level, _ in CASES if level is not None]
    for label in ("none", *levels):
        print(f"{label:8s} {wall[label]:7.2f} s  x{wall[label] / base:5.2f}  CPU x{cpu[label] / cpu['none']:5.2f}  "
              f"own {own[label] / base:6.1%}  {size[label]:6.2f} MB")
    command = "`python benchmarks/recording_overhead.py`"
    cells = " | ".join(f"{wall[label]:.2f} (x{wall[label] / base:.2f})" for label in levels)
    cpus = ", ".join(f"x{cpu[label] / cpu['none']:.2f}" for label in levels)
    shares = ", ".join(f"{own[label] / base:.0%}" for label in levels)
    sizes = ", ".join(f"{size[label]:.2f}" for label in levels)
    append_row(SECTION, INTRO + HEADER, f"| {datetime.now(timezone.utc):%Y-%m-%d} | {command} | {machine()} | {base:.2f} | {cells} | "
               f"{cpus} | {shares} | {sizes} | {load:.1f} |")


if __name__ == "__main__":
    main()
