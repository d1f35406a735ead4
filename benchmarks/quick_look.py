"""The phase map's quick look: wall and CPU time of the command the README names, and its outcomes.

    python benchmarks/quick_look.py [--label TEXT]

Runs ``python -m pipeline.studies phase --map gamma_beta --ds 0.02 --refine 0 --no-estimate`` into a
scratch ``--out`` (its cell store there too, so every cell is computed), and reports the wall time, the
CPU time of the whole process tree, the cells' own CPU time (the ``cpu_seconds`` of the map's table),
the most expensive cell, and the cells whose outcome differs from the committed map
(``benchmarks/phase/gamma_beta_ds0_02.csv``).  The command runs in the scratch folder, so the code
is that of PYTHONPATH (or the installed package): with PYTHONPATH pointing at another checkout the
same script measures that code, and a before and an after run one after the other at the same load.
Appends one row to the ``## Phase maps: the quick look`` section of ``benchmarks/ARCHIVE.md``.
"""
from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from datetime import datetime, timezone
from pathlib import Path

import pandas as pd

from results import append_row, machine

COMMAND = ["-m", "pipeline.studies", "phase", "--map", "gamma_beta", "--ds", "0.02", "--refine", "0",
           "--no-estimate"]
COMMITTED = Path(__file__).resolve().parent / "phase" / "gamma_beta_ds0_02.csv"
KEYS = ["model.gamma", "model.beta"]
SECTION = "## Phase maps: the quick look"
INTRO = ("`python -m pipeline.studies phase --map gamma_beta --ds 0.02 --refine 0 --no-estimate` "
         "(`benchmarks/quick_look.py`): 1025 cells in two batch jobs. *process tree CPU*: the command and its "
         "jobs; *cells CPU*: the cells' own runs; *outcomes changed*: cells whose outcome differs from the "
         "committed `benchmarks/phase/gamma_beta_ds0_02.csv`; *load*: the 1-minute load average before and "
         "after (the machine is shared).\n\n")
HEADER = ("| date (UTC) | code | machine | wall s | process tree CPU s | cells CPU s | costliest cell CPU s | "
          "outcomes changed | load |\n|---|---|---|---|---|---|---|---|---|\n")


def children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--label", default="", help="what code was measured (a commit), for the row")
    args = parser.parse_args()
    load = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as out:
        clock, cpu = time.monotonic(), children_cpu()
        subprocess.run([sys.executable, *COMMAND, "--out", out], check=True, capture_output=True,
                       env={**os.environ, "CI": "1"}, cwd=out)  # not a checkout: PYTHONPATH picks the code
        wall, cpu = time.monotonic() - clock, children_cpu() - cpu
        table = pd.read_csv(Path(out) / COMMITTED.name)
    both = pd.read_csv(COMMITTED).merge(table, on=KEYS, suffixes=("_committed", ""))
    changed = int((both.outcome_committed != both.outcome).sum()) + len(table) - len(both)
    row = (f"| {datetime.now(timezone.utc):%Y-%m-%d %H:%M} | {args.label} | {machine()} | {wall:.0f} | {cpu:.0f} | "
           f"{table.cpu_seconds.sum():.0f} | {table.cpu_seconds.max():.2f} | {changed} | "
           f"{load:.1f} -> {os.getloadavg()[0]:.1f} |")
    append_row(SECTION, INTRO + HEADER, row)
    print(row)


if __name__ == "__main__":
    main()
