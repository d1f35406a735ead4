"""Overhead of the Rerun recording at each level, measured as whole processes against ``recording=off``.

    python benchmarks/recording_overhead.py [--repeat 3] [--before DIR] [--ds 0.005] [--T 12]

Runs ``python -m pipeline +experiment=two_obstacles solver.ds=0.005 solver.T=12``
(the paper's Simulation 2, gamma = 7, 2400 steps; ``--ds`` and ``--T`` make the
solve shorter, as a faster solver core would) with ``recording=off``, the
default level (``full``, curve every 5th step), ``full`` every step and
``series``, the cases taking turns ``--repeat`` times.  ``--before DIR`` also
runs the same commands in another checkout (e.g. a ``git worktree`` of the base
commit), interleaved with this one, so both columns come from one run on one
machine load.  For each level the table gives the median wall time of the
process, its overhead over ``recording=off`` as a share of the solve (the
summary's ``seconds_regular + seconds_pushout``) and in microseconds per step,
and the size of the recording; the rows go into the ``## Recording overhead,
whole processes`` section of ``benchmarks/ARCHIVE.md``.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from datetime import datetime, timezone
from pathlib import Path

from results import append_row, machine

ROOT = Path(__file__).resolve().parent.parent
EXPERIMENT = "+experiment=two_obstacles"
#: (label, overrides)
CASES = (("off", ["recording=off"]), ("default", []), ("full/1", ["recording.every=1"]),
         ("series", ["recording.level=series"]))
SECTION = "## Recording overhead, whole processes"
INTRO = ("`python -m pipeline +experiment=two_obstacles solver.ds=0.005 solver.T=12` (Simulation 2, gamma = 7, "
         "2400 steps; *run* gives ds and T where a shorter solve was measured) as whole processes, each level "
         "against `recording=off`, median of the interleaved repeats "
         "(`benchmarks/recording_overhead.py`). *s*: wall time of the process; *share*: (s - s_off) / solve, the "
         "solve being the summary's `seconds_regular + seconds_pushout` of the `off` run; *us/step*: "
         "(s - s_off) / steps; *MB*: the recording. *load*: the 1-minute load average at the start (the "
         "machine is shared).\n\n")
HEADER = ("| date | checkout | run | machine | repeats | off s (solve s) | default s, share, us/step, MB | full/1 s, "
          "share, us/step, MB | series s, share, us/step, MB | load |\n|---|---|---|---|---|---|---|---|---|---|\n")


def run_once(repo: Path, run: list[str], overrides: list[str], out: Path) -> tuple[float, dict, float]:
    """One process: wall seconds, its summary row, the recording's size in MB."""
    command = [str(repo / ".venv" / "bin" / "python"), "-m", "pipeline", *run, *overrides, f"hydra.run.dir={out}"]
    clock = time.perf_counter()
    subprocess.run(command, cwd=repo, check=True, capture_output=True, env={**os.environ, "CI": "1"})
    wall = time.perf_counter() - clock
    rrd = out / "recording.rrd"
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed", summary["message"]
    return wall, summary, rrd.stat().st_size / 1e6 if rrd.exists() else 0.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--before", type=Path, default=None, help="another checkout to measure the same way")
    parser.add_argument("--ds", type=float, default=0.005, help="grid step of the run (default 0.005)")
    parser.add_argument("--T", type=float, default=12.0, help="final time of the run (default 12)")
    args = parser.parse_args()
    run = [EXPERIMENT, f"solver.ds={args.ds:g}", f"solver.T={args.T:g}"]
    load = os.getloadavg()[0]
    checkouts = {"after": ROOT, **({"before": args.before.resolve()} if args.before else {})}
    runs = {(name, label): [] for name in checkouts for label, _ in CASES}
    with tempfile.TemporaryDirectory() as scratch:
        for k in range(args.repeat):
            for name, repo in checkouts.items():
                for label, overrides in CASES:
                    runs[name, label].append(run_once(repo, run, overrides, Path(scratch) / f"{name}-{label}-{k}"))
    for name in checkouts:
        wall = {label: statistics.median(r[0] for r in runs[name, label]) for label, _ in CASES}
        off = runs[name, "off"]
        solve = statistics.median(r[1]["seconds_regular"] + r[1]["seconds_pushout"] for r in off)
        steps = off[0][1]["steps"]
        cells = []
        for label, _ in CASES[1:]:
            extra = wall[label] - wall["off"]
            size = statistics.median(r[2] for r in runs[name, label])
            cells.append(f"{wall[label]:.2f}, {extra / solve:+.2f}, {extra / steps * 1e6:.0f}, {size:.2f}")
            print(f"{name:6s} {label:8s} {wall[label]:7.2f} s  share {extra / solve:+.2f}  "
                  f"{extra / steps * 1e6:6.0f} us/step  {size:6.2f} MB")
        print(f"{name:6s} off      {wall['off']:7.2f} s  (solve {solve:.2f} s, {steps} steps)")
        append_row(SECTION, INTRO + HEADER,
                   f"| {datetime.now(timezone.utc):%Y-%m-%d} | {name} | ds {args.ds:g}, T {args.T:g} | {machine()} | "
                   f"{args.repeat} | "
                   f"{wall['off']:.2f} ({solve:.2f}) | {' | '.join(cells)} | {load:.1f} |")


if __name__ == "__main__":
    sys.exit(main())
