"""What a phase-map cell costs besides its solve: a process per job, a Hydra job, a batch cell; and the error estimate.

CPU time, not wall time (the machine is shared: a loaded core stretches the wall
time, not the CPU time), seconds per cell of Simulation 2 at ds 0.02:

- *process*: ``python -m pipeline +experiment=two_obstacles model.gamma=4 solver.ds=0.02 recording=off``,
  the CPU time of the command minus that of the same run inside a batch (start-up, imports, the
  numba cache, composition, Hydra), median of ``--repeat``: what one job per cell pays;
- *Hydra job*: a ``-m`` sweep of ``--cells`` values of gamma with the serial launcher,
  (CPU time - the process overhead - the cells' own CPU time) / cells;
- *batch cell*: the same cells through :func:`pipeline.studies.batch.run_cells` in this process,
  (CPU time - the cells' own CPU time in the solver) / cells;
- *error estimate*: the paper's three cases of Simulation 2 at ds 0.01 with and without
  ``solver.error_estimate=true``, the ratio of the CPU times.

Appends one row to the ``## Phase maps`` section of ``benchmarks/ARCHIVE.md``.

    .venv/bin/python benchmarks/phase_costs.py [--repeat 3] [--cells 8]
"""
from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from results import append_row, machine

from pipeline.studies.batch import run_cells
from pipeline.tables.io import read_json

S2 = ["+experiment=two_obstacles", "solver.ds=0.02"]
SECTION = "## Phase maps"
INTRO = ("Per-cell overhead and the cost of the error estimate (`benchmarks/phase_costs.py`): CPU seconds per "
         "cell beyond its solve, Simulation 2 at ds 0.02 (solve: the cell's own CPU time); the error estimate's "
         "extra CPU time at ds 0.01 (the paper's three cases). *load*: the 1-minute load average before the "
         "benchmark (the machine is shared).\n\n")
HEADER = ("| date | machine | process per job s | Hydra job in a sweep s | batch cell s | cell solve s | "
          "error estimate extra | load |\n|---|---|---|---|---|---|---|---|\n")
ENV = {**os.environ, "CI": "1", "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}


def children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def command_cpu(args: list[str]) -> float:
    """CPU time of ``python -m pipeline ARGS``."""
    before = children_cpu()
    subprocess.run([sys.executable, "-m", "pipeline", *args, "recording=off"], check=True, capture_output=True,
                   env=ENV)
    return children_cpu() - before


def batch(overrides: list[str], gammas: list[float]) -> tuple[float, float]:
    """CPU time of running the cells in this process, and the sum of the cells' own."""
    with tempfile.TemporaryDirectory() as root:
        cells = [{"id": str(i), "values": {"model.gamma": g}} for i, g in enumerate(gammas)]
        clock = time.process_time()
        run_cells(overrides, cells, Path(root))
        return time.process_time() - clock, sum(read_json(Path(root) / f"{c['id']}.json")["cpu_seconds"] for c in cells)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--cells", type=int, default=8)
    args = parser.parse_args()
    load = os.getloadavg()[0]
    gammas = [float(g) for g in np.linspace(3, 8, args.cells).round(3)]
    batch(S2, [4.0])  # the kernels loaded from the cache, the config store filled
    solve = batch(S2, [4.0])[1]
    with tempfile.TemporaryDirectory() as root:
        process = statistics.median(command_cpu([*S2, "model.gamma=4", f"hydra.run.dir={root}/{i}"]) - solve
                                    for i in range(args.repeat))
        sweep_cpu = command_cpu(["-m", *S2, "model.gamma=" + ",".join(map(str, gammas)), f"hydra.sweep.dir={root}/m"])
    total, cells = batch(S2, gammas)
    sweep = (sweep_cpu - process - cells) / len(gammas)
    plain, estimated = (batch(["+experiment=two_obstacles", "solver.ds=0.01", f"solver.error_estimate={flag}"],
                              [3.0, 4.0, 7.0])[1] for flag in ("false", "true"))
    row = (f"| {datetime.now(timezone.utc):%Y-%m-%d %H:%M} | {machine()} | {process:.2f} | {sweep:.3f} | "
           f"{(total - cells) / len(gammas):.3f} | {cells / len(gammas):.2f} | {estimated / plain - 1:+.0%} | {load:.1f} |")
    append_row(SECTION, INTRO + HEADER, row)
    print(row)


if __name__ == "__main__":
    main()
