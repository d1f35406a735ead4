"""Where a run's time outside the two operators goes, part by part (issue 21, item 3).

    python benchmarks/rest_parts.py [--repeat 5] [--ds 0.005] [--T 12]

Runs the run of ``python -m pipeline +experiment=two_obstacles solver.ds=DS solver.T=T recording=off``
(the same config, composed by :func:`pipeline.config.compose.compose`, run by
:func:`pipeline.run.experiment.run_experiment`) ``--repeat`` times, each in a new process (so each
pays the first calls a real run pays), with a clock around each part of what
``benchmarks/step_overhead.py`` calls the *rest*:

- a block of steps' compiled call (``stemsolver.run.solver.block``: the operators, the records' figures,
  the boxing of its arguments and results) and the Python of ``Simulation.block`` around it (the
  grids of the steps' times and their weights, the arguments, the work's counters, the records);
- the sinks (``Outputs.block``, a block of steps at a time): the block's metrics columns
  (``StepBlock.columns``), the metrics table (``MetricsTable.on_block``) and its flushes
  (``GrowingTable.flush``: the first one of the process apart), the extremes and the progress bar; the
  close of the sinks (``Outputs.close``);
- the simulation's own loop: the stream (``stream``) less the blocks (``Simulation.block``) and the
  sinks.

Only the calls made while the run streams its steps are counted (not those of its setup, such as
the block of a copy that :meth:`stemsolver.Simulation.prepare` makes to load the kernels).

Prints the medians over the processes of each part's total and of its time a call (a step for the
blocks' parts and the loop, a block of steps for the sinks), and the
summary's solve and rest (``seconds_total`` less the setup and the two operators).  A clock costs
about 0.3 us a call, counted in the part it wraps (and in the parts that contain it).
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parents[1]
#: The parts timed on their own, in the table's order (the flushes and the loop follow).
ORDER = ("block: its compiled call", "sinks", "sinks: metrics columns", "sinks: metrics table", "sinks: extremes",
         "sinks: progress bar", "close of the sinks")


def clocked(owner, name: str, label: str, each: dict, streaming: list) -> None:
    """Replace ``owner.name`` by the same callable with a clock that keeps the seconds of each call in
    ``each[label]``: of every call of the stream and of the sinks' close, of the others' only while the
    run streams its steps (``streaming[0]``, which the stream sets)."""
    inner = getattr(owner, name)

    def call(*args, **kwargs):
        counted, outermost = streaming[0] or label in ("stream", "close of the sinks"), label == "stream"
        streaming[0] = streaming[0] or outermost
        clock = time.perf_counter()
        try:
            return inner(*args, **kwargs)
        finally:
            if counted:
                each[label].append(time.perf_counter() - clock)
            if outermost:
                streaming[0] = False

    setattr(owner, name, call)


def one_run(ds: float, T: float) -> dict:
    """The parts of one run in this process: {label: [seconds of each call]} and the summary's figures."""
    import pipeline.run.experiment as experiment
    import pipeline.run.sinks as sinks
    import pipeline.tables.io as io
    import stemsolver.run.records as records
    import stemsolver.run.solver as solver
    from pipeline.config.compose import compose

    each, streaming = defaultdict(list), [False]
    for owner, name, label in [  # ORDER's parts, the steps, the flushes and the stream
            (solver.Simulation, "block", "block"), (solver, "block", "block: its compiled call"),
            (experiment.Outputs, "block", "sinks"),
            (records.StepBlock, "columns", "sinks: metrics columns"),
            (sinks.MetricsTable, "on_block", "sinks: metrics table"), (io.GrowingTable, "flush", "flushes"),
            (sinks.Extremes, "on_block", "sinks: extremes"), (sinks.ProgressBar, "on_block", "sinks: progress bar"),
            (experiment.Outputs, "close", "close of the sinks"), (experiment, "stream", "stream")]:
        clocked(owner, name, label, each, streaming)
    with tempfile.TemporaryDirectory() as out:
        cfg = compose(["+experiment=two_obstacles", f"solver.ds={ds}", f"solver.T={T}", "recording=off"],
                      output_dir=f"{out}/run")
        row = experiment.run_experiment(cfg, progress=False)
    solve = row["seconds_regular"] + row["seconds_pushout"]
    return {"each": dict(each), "solve": solve,
            "rest": row["seconds_total"] - row["seconds_setup"] - solve, "steps": row["steps"]}


def parts(run: dict) -> dict[str, tuple[float, float]]:
    """{part: (total seconds, seconds a call)} of one run, with the loop's own time derived."""
    each, total = run["each"], {label: sum(calls) for label, calls in run["each"].items()}
    flushes = each.get("flushes", [])
    steps = run["steps"]
    out = {label: (total[label], total[label] / (steps if label.startswith("block") else len(each[label])))
           for label in ORDER if label in each}
    if flushes:
        out["flushes: the first"] = (flushes[0], flushes[0])
        if len(flushes) > 1:
            out["flushes: the others"] = (sum(flushes[1:]), float(np.median(flushes[1:])))
    loop = total["stream"] - total["block"] - total["sinks"]
    out["loop: the stream less the blocks and sinks (a step)"] = (loop, loop / steps)
    inside = total["block: its compiled call"] - run["solve"]
    out["block: its compiled call less the two operators (a step)"] = (inside, inside / steps)
    around = total["block"] - total["block: its compiled call"]
    out["block: the Python around its call (a step)"] = (around, around / steps)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--ds", type=float, default=0.005)
    parser.add_argument("--T", type=float, default=12.0)
    parser.add_argument("--one", action="store_true", help=argparse.SUPPRESS)  # a child: one run, as JSON
    args = parser.parse_args()
    if args.one:
        print(json.dumps(one_run(args.ds, args.T)))
        return
    env = dict(os.environ, PYTHONPATH=str(HERE), OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    command = [sys.executable, __file__, "--one", "--ds", str(args.ds), "--T", str(args.T)]
    subprocess.run(command[:2] + ["--one", "--ds", "0.05", "--T", "1"], env=env, check=True, capture_output=True)
    load = os.getloadavg()[0]
    runs = [json.loads(subprocess.run(command, env=env, check=True, capture_output=True, text=True).stdout
                       .splitlines()[-1]) for _ in range(args.repeat)]
    print(f"two_obstacles, ds {args.ds}, T {args.T}, recording=off, {runs[0]['steps']} steps; median of "
          f"{args.repeat} processes; 1-min load average {load:.1f} before, {os.getloadavg()[0]:.1f} after\n")
    for name in ("solve", "rest"):
        print(f"{name}: {np.median([run[name] for run in runs]) * 1e3:.1f} ms")
    print(f"rest / solve: {np.median([run['rest'] / run['solve'] for run in runs]):.3f}; rest per step: "
          f"{np.median([run['rest'] / run['steps'] for run in runs]) * 1e6:.1f} us")
    print("\n| part | total [ms] | a call [us] |\n|---|---|---|")
    tables = [parts(run) for run in runs]
    for label in tables[0]:
        total = np.median([table[label][0] for table in tables]) * 1e3
        call = np.median([table[label][1] for table in tables]) * 1e6
        print(f"| {label} | {total:.2f} | {call:.2f} |")


if __name__ == "__main__":
    main()
