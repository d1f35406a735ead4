"""What the Rerun recording costs a user, measured as whole processes of the command against ``recording=off``.

    python benchmarks/recording_overhead.py [--repeat 5] [--before DIR] [--T 2] [--ds 0.005] [--levels]

Runs ``python -m pipeline +experiment=two_obstacles`` (the paper's Simulation 2,
gamma = 7, 890 steps at the experiment's own ds 0.01 and T 9; ``--ds`` and
``--T`` change the run, ``--T 2`` is a short one) with ``recording=off`` and at
the default level (``full``, curve every 5th step); ``--levels`` adds ``full``
every step and ``series``.  ``--before DIR`` runs the same commands with another
checkout on ``PYTHONPATH`` (e.g. a ``git worktree`` of the base commit),
interleaved with this one, so both columns come from one run on one machine
load.  The numba cache of each checkout must be warm (run the command once).
Every process starts from a scratch working directory with ``CI=1``.

For each checkout and level the table gives the median wall time of the whole
process, the median solve (the summary's ``seconds_regular + seconds_pushout``:
what the recording slows the solver down by, when both share the cores), the
overhead over ``recording=off`` as a share of the ``off`` solve, the CPU time
of the process and its children, and the size of the recording; the rows go into the ``## Recording overhead, in the run's process
against a writer process`` section of ``benchmarks/ARCHIVE.md``.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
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
CASES = (("off", ["recording=off"]), ("default", []))
LEVELS = (("full/1", ["recording.every=1"]), ("series", ["recording.level=series"]))
SECTION = "## Recording overhead, in the run's process against a writer process"
INTRO = ("`python -m pipeline +experiment=two_obstacles` (Simulation 2, gamma = 7; *run* gives the overrides) "
         "as whole processes from a scratch directory, warm numba cache, each level against `recording=off`, "
         "medians of the interleaved repeats (`benchmarks/recording_overhead.py`). *s*: wall time of the "
         "process; *solve*: the summary's `seconds_regular + seconds_pushout`; *share*: (s - s_off) / solve_off; "
         "*CPU*: user + system seconds of the process and its children; *MB*: the recording. *load*: the 1-minute load average at the start and the end.\n\n")
HEADER = ("| date | checkout | run | machine | repeats | off s (solve s, CPU s) | level: s, solve s, share, CPU s, MB "
          "| load |\n"
          "|---|---|---|---|---|---|---|---|\n")


def run_once(repo: Path, run: list[str], overrides: list[str], out: Path) -> tuple[float, float, float, float]:
    """One process: wall seconds, the solve's seconds, the recording's size in MB, CPU seconds of the process
    and its children (user + system)."""
    command = [sys.executable, "-m", "pipeline", *run, *overrides, f"hydra.run.dir={out}"]
    out.parent.mkdir(parents=True, exist_ok=True)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    clock = time.perf_counter()
    subprocess.run(command, cwd=out.parent, check=True, capture_output=True,
                   env={**os.environ, "CI": "1", "PYTHONPATH": str(repo)})
    wall = time.perf_counter() - clock
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed", summary["message"]
    rrd = out / "recording.rrd"
    return (wall, summary["seconds_regular"] + summary["seconds_pushout"], rrd.stat().st_size / 1e6 if rrd.exists() else 0.0,
            cpu)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                     formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    parser.add_argument("--repeat", type=int, default=5, help="interleaved repeats of every case")
    parser.add_argument("--before", type=Path, default=None, help="another checkout to measure the same way")
    parser.add_argument("--ds", type=float, default=None, help="grid step of the run (default: the experiment's)")
    parser.add_argument("--T", type=float, default=None, help="final time of the run (default: the experiment's)")
    parser.add_argument("--levels", action="store_true", help="also full every step and series")
    args = parser.parse_args()
    run = [EXPERIMENT, *([f"solver.ds={args.ds:g}"] if args.ds else []), *([f"solver.T={args.T:g}"] if args.T else [])]
    cases = CASES + (LEVELS if args.levels else ())
    load = os.getloadavg()[0]
    checkouts = {"this": ROOT, **({"before": args.before.resolve()} if args.before else {})}
    runs = {(name, label): [] for name in checkouts for label, _ in cases}
    with tempfile.TemporaryDirectory() as scratch:
        for k in range(args.repeat):
            for name, repo in checkouts.items():
                for label, overrides in cases:
                    runs[name, label].append(run_once(repo, run, overrides, Path(scratch) / f"{name}-{label}-{k}" / "run"))
    load_end = os.getloadavg()[0]
    label_run = " ".join(run[1:]) or "ds 0.01, T 9"
    for name, repo in checkouts.items():
        med = {label: [statistics.median(r[i] for r in runs[name, label]) for i in range(4)] for label, _ in cases}
        off_wall, off_solve, _, off_cpu = med["off"]
        cells = []
        print(f"{name:6s} ({repo}) off {off_wall:6.2f} s, solve {off_solve:5.2f} s, CPU {off_cpu:5.2f} s")
        for label, _ in cases[1:]:
            wall, solve, size, cpu = med[label]
            share = (wall - off_wall) / off_solve
            cells.append(f"{label}: {wall:.2f}, {solve:.2f}, {share:+.2f}, {cpu:.2f}, {size:.2f}")
            print(f"{name:6s} {label:8s} {wall:6.2f} s, solve {solve:5.2f} s, share {share:+.2f}, CPU {cpu:5.2f} s, "
                  f"{size:5.2f} MB; walls {', '.join(f'{r[0]:.2f}' for r in runs[name, label])}")
        append_row(SECTION, INTRO + HEADER,
                   f"| {datetime.now(timezone.utc):%Y-%m-%d %H:%M} | {name} | {label_run} | {machine()} | {args.repeat} | "
                   f"{off_wall:.2f} ({off_solve:.2f}, {off_cpu:.2f}) | {'; '.join(cells)} | {load:.1f}, {load_end:.1f} |")


if __name__ == "__main__":
    sys.exit(main())
