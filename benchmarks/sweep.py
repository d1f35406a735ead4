"""A 3-job sweep with the joblib launcher against the same jobs run one after the other.

Runs ``python -m pipeline -m +experiment=two_obstacles model.gamma=3,4,7
recording=off`` (the paper's three cases of Simulation 2) with
``hydra/launcher=joblib`` and with Hydra's serial ``basic`` launcher, each
``--repeat`` times (median of the wall times of the whole command, start-up
included, as a user sees it), and appends one row to the ``## Sweep`` section
of ``benchmarks/ARCHIVE.md``.

    .venv/bin/python benchmarks/sweep.py [--repeat 3] [extra overrides, e.g. solver.ds=0.02]
"""
from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from datetime import datetime, timezone
from pathlib import Path

import pandas as pd

from results import append_row, machine

JOBS = ("+experiment=two_obstacles", "model.gamma=3,4,7", "recording=off")
LAUNCHERS = ("basic", "joblib")
SECTION = "## Sweep"
INTRO = ("A 3-job sweep with the joblib launcher against the same jobs run one after the other "
         "(`benchmarks/sweep.py`): wall time of the whole command, start-up included, median of 3. "
         "*load before*: the 1-minute load average when the benchmark started (the machine may be shared).\n\n")
HEADER = ("| date | command | machine | serial (basic) s | parallel (joblib) s | serial / parallel | sum of job times s | load before |\n"
          "|---|---|---|---|---|---|---|---|\n")


def sweep(launcher: str, overrides: list[str]) -> tuple[float, float]:
    """Wall time of one sweep command, and the sum of its jobs' own ``seconds_total``."""
    with tempfile.TemporaryDirectory() as root:
        clock = time.perf_counter()
        subprocess.run([sys.executable, "-m", "pipeline", "-m", f"hydra/launcher={launcher}", *JOBS, *overrides,
                        f"hydra.sweep.dir={root}"], check=True, capture_output=True, env={**os.environ, "CI": "1"})
        wall = time.perf_counter() - clock
        runs = pd.read_parquet(Path(root) / "runs.parquet")
    assert (runs["status"] == "completed").all(), runs[["overrides", "status", "message"]]
    return wall, float(runs["seconds_total"].sum())






def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("overrides", nargs="*", help="extra overrides for every job")
    args = parser.parse_args()
    load = os.getloadavg()[0]
    times = {launcher: [] for launcher in LAUNCHERS}
    for _ in range(args.repeat):
        for launcher in LAUNCHERS:
            times[launcher].append(sweep(launcher, args.overrides))
    serial, parallel = (statistics.median(w for w, _ in times[launcher]) for launcher in LAUNCHERS)
    jobs = statistics.median(s for _, s in times["basic"])
    command = f"`python -m pipeline -m hydra/launcher=... {' '.join([*JOBS, *args.overrides])}`"
    row = (f"| {datetime.now(timezone.utc):%Y-%m-%d} | {command} | {machine()} | {serial:.2f} | {parallel:.2f} | "
           f"{serial / parallel:.2f} | {jobs:.2f} | {load:.1f} |")
    append_row(SECTION, INTRO + HEADER, row)
    print(row)


if __name__ == "__main__":
    main()
