"""The speed targets of the compiled core, measured on this code and on a baseline checkout in one run.

    python benchmarks/targets.py [--baseline DIR] [--repeats R] [--rounds K] [--no-fine-baseline] [--pushout-tol TOL]

Each code tree (this one, and DIR: a checkout of an earlier commit) is measured
in its own process with the same interpreter, one after the other (``--rounds K``:
K times in turn, A B A B ..., so that a drift of the machine's speed over the run
reaches both trees alike), pinned to one core with single-threaded BLAS, after a warm-up run that compiles (or loads)
every kernel the scene needs.  Only the public solver API is used, so both trees
run this file: the scene is this tree's :mod:`stemsolver.problem.paper`, built from the
solver under measurement, and a baseline without ``Simulation.step()`` makes its
one step from the parts every version has (the scheme and the push-out).

- ``rotation``, ``midpoint``: Simulation 2 (gamma 7, T 12, ds 0.005), seconds of
  the solve (``Simulation.steps()``), median of R runs, with the push-out's
  ``pushout_tol`` of ``--pushout-tol`` (by default the solver's); ``rounds / contact
  step``: the push-out rounds per step that ran a push-out round, of the ``rotation``
  run and of the ``ds 0.01`` run (the KKT stop of :mod:`stemsolver.pushout.sqp` needs
  a round whose step is below tol, so a smaller tol costs rounds);
- ``ds 0.01``, ``ds 0.0025``: the ``rotation`` run at ds 0.01 (median of R) and at
  ds 0.0025 (one run);
- ``fine``: Simulation 2 (gamma 7, T 9, ds 0.001, ``rotation``), one run;
- ``N=2000``, ``N=4000``: one step (regular step and push-out) from the
  Simulation 2 state at t = 5 resampled onto N segments, median of 21, and the
  ratio of the two;
- ``planar``, ``3D``: Simulation 2 (T 9, ds 0.01, ``rotation``) in the plane and
  lifted to the vertical plane (x, z) of space, and the ratio of the two;
- ``vine_branch_3d``: the experiment of that name (conf/experiment) at its own
  resolution, median of R runs of the solve.

Every timed row is measured twice, as wall time and as the CPU time of the
process (``time.process_time``), which a loaded machine inflates much less.
Prints one table, a wall and a CPU column per tree (the median of its rounds), and
the ratio baseline / this code of the CPU times (the median of the rounds' ratios).
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from cost_per_step import Stem, resampled  # this file's folder is on sys.path when it runs

HERE = Path(__file__).resolve().parents[1]
ROWS = ("rotation", "midpoint", "rounds / contact step", "ds 0.01", "rounds / contact step, ds 0.01", "ds 0.0025", "fine",
        "N=2000", "N=4000", "N=4000 / N=2000", "planar", "3D", "3D / planar", "vine_branch_3d")


def paper():
    """:mod:`stemsolver.problem.paper` of the solver under measurement (``stemsolver.paper`` in a
    baseline of the flat layout)."""
    try:
        from stemsolver.problem import paper
    except ImportError:
        from stemsolver import paper
    return paper


def scene_2(dim: int = 2):
    """Simulation 2, gamma = 7, in the plane or in the vertical plane (x, z) of space."""
    return paper().simulation2(7.0, dim=dim)


def clocks() -> np.ndarray:
    """The wall and the CPU clock of this process, in seconds."""
    return np.array([time.perf_counter(), time.process_time()])


def timed(sim) -> np.ndarray:
    """Seconds (wall, CPU) of the whole solve of the simulation ``sim``, and its push-out rounds per
    step that ran a round."""
    clock = clocks()
    contact = sum(record.pushout_iterations > 0 for record in sim.steps())
    seconds = clocks() - clock
    assert sim.summary.status == "completed", sim.summary.message
    return np.append(seconds, sim.work.qp_solves / max(contact, 1))


def solve(ds: float, T: float, scheme: str, dim: int = 2, tol: dict | None = None) -> np.ndarray:
    """``timed`` of one whole solve of Simulation 2 (``tol``: the ``pushout_tol`` option, if given)."""
    from stemsolver import Simulation, SolverOptions
    return timed(Simulation(*scene_2(dim), SolverOptions(ds=ds, T=T, scheme=scheme, **(tol or {}))))


def vine_branch_3d() -> tuple:
    """(scene, model, options) of the experiment ``vine_branch_3d``, composed by the pipeline of the tree
    under measurement (``pipeline.build`` and ``pipeline.reference`` in a baseline of the flat layout)."""
    import tempfile
    try:
        from pipeline.config.build import build
        from pipeline.studies.reference import compose_config
    except ImportError:
        from pipeline.build import build
        from pipeline.reference import compose_config
    with tempfile.TemporaryDirectory() as out:
        return build(compose_config(["+experiment=vine_branch_3d", "recording=off"], out))


def step_at(curve: np.ndarray, n: int, repeats: int = 21) -> np.ndarray:
    """Median seconds (wall, CPU) of one step (regular step with growth, then the push-out) at N = n."""
    from stemsolver import Simulation, SolverOptions
    scene, model = scene_2()
    k, h = resampled(curve, n)
    options = SolverOptions(ds=h[0], T=float(h.sum()) + 2 * h[0], scheme="rotation")
    times = []
    for _ in range(repeats):
        state = Stem(k, h, h[0], model.alpha)
        if hasattr(Simulation, "step"):
            sim = Simulation(scene, model, options, start=state)
            clock = clocks()
            sim.step()
        else:  # a baseline before the step as a unit
            sim = Simulation(scene, model, options)
            clock = clocks()
            sim.scheme.advance(state, sim.growth, state.t + h[0])
            sim.push_out(state)
        times.append(clocks() - clock)
    return np.median(times, axis=0)


def measure(repeats: int, fine: bool, pushout_tol: float | None) -> dict[str, list[float]]:
    """Every row, as (wall, CPU) seconds or their ratios, for the stemsolver on sys.path."""
    from stemsolver import Simulation, SolverOptions, simulate
    os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    for scheme in ("rotation", "midpoint"):  # warm-up: compile or load the kernels
        solve(0.05, 3.0, scheme)
    solve(0.05, 3.0, "rotation", dim=3)
    tol = None if pushout_tol is None else {"pushout_tol": pushout_tol}
    out = {scheme: np.median([solve(0.005, 12.0, scheme, tol=tol) for _ in range(repeats)], axis=0)
           for scheme in ("rotation", "midpoint")}
    out["rounds / contact step"] = np.full(2, out["rotation"][2])
    out["ds 0.01"] = np.median([solve(0.01, 12.0, "rotation", tol=tol) for _ in range(repeats)], axis=0)
    out["rounds / contact step, ds 0.01"] = np.full(2, out["ds 0.01"][2])
    out["ds 0.0025"] = solve(0.0025, 12.0, "rotation", tol=tol)
    out["fine"] = solve(0.001, 9.0, "rotation") if fine else np.full(3, np.nan)
    curve = simulate(*scene_2(), SolverOptions(ds=0.005, T=5.0, scheme="rotation")).records[-1].P
    for n in (2000, 4000):
        step_at(curve, n, 3)
        out[f"N={n}"] = step_at(curve, n)
    out["N=4000 / N=2000"] = out["N=4000"] / out["N=2000"]
    out["planar"] = np.median([solve(0.01, 9.0, "rotation") for _ in range(repeats)], axis=0)
    out["3D"] = np.median([solve(0.01, 9.0, "rotation", dim=3) for _ in range(repeats)], axis=0)
    out["3D / planar"] = out["3D"] / out["planar"]
    vine = vine_branch_3d()
    timed(Simulation(*vine))  # warm-up: the kernels of its shapes in space
    out["vine_branch_3d"] = np.median([timed(Simulation(*vine)) for _ in range(repeats)], axis=0)
    return {row: [float(v) for v in value[:2]] for row, value in out.items()}


def run_tree(tree: Path, repeats: int, fine: bool, pushout_tol: float | None) -> dict[str, list[float]]:
    env = dict(os.environ, PYTHONPATH=str(tree), OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    args = ([sys.executable, __file__, "--measure", "--repeats", str(repeats)] + ([] if fine else ["--no-fine"])
            + ([] if pushout_tol is None else ["--pushout-tol", str(pushout_tol)]))
    done = subprocess.run(args, env=env, cwd=tree, capture_output=True, text=True, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", type=Path, help="a checkout of the code to compare with")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--rounds", type=int, default=1, help="measure the trees in turn this many times")
    parser.add_argument("--no-fine", action="store_true", help="skip the ds = 0.001 run")
    parser.add_argument("--no-fine-baseline", action="store_true", help="skip the ds = 0.001 run of the baseline")
    parser.add_argument("--pushout-tol", type=float, help="pushout_tol of the rotation and midpoint rows")
    parser.add_argument("--measure", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.measure:
        print(json.dumps(measure(args.repeats, not args.no_fine, args.pushout_tol)))
        return
    load = os.getloadavg()[0]
    trees = {"this code": HERE} | ({"baseline": args.baseline.resolve()} if args.baseline else {})
    rounds = [{name: run_tree(tree, args.repeats, not args.no_fine and not (name == "baseline" and args.no_fine_baseline),
                              args.pushout_tol)
               for name, tree in trees.items()} for _ in range(args.rounds)]
    results = {name: {row: np.median([done[name][row] for done in rounds], axis=0).tolist() for row in ROWS}
               for name in trees}
    print(f"one core, median of {args.repeats} (one-step rows: of 21) in each of {args.rounds} round(s) of the trees in "
          f"turn; 1-min load average {load:.1f} before, {os.getloadavg()[0]:.1f} after\n")
    names = list(results)
    unit = {row: "" if "/" in row else " [s]" for row in ROWS}
    heads = [f"{name} {clock}" for name in names for clock in ("wall", "CPU")]
    both = len(names) == 2
    print("| | " + " | ".join(heads) + (" | baseline / this code (CPU) |" if both else " |"))
    print("|---" * (len(heads) + 1 + both) + "|")
    for row in ROWS:
        cells = [f"{value:.4g}" for name in names for value in results[name][row]]
        ratio = [f"{np.median([done['baseline'][row][1] / done['this code'][row][1] for done in rounds]):.3g}"
                  if "/" not in row else ""] if both else []
        print(f"| {row}{unit[row]} | " + " | ".join(cells + ratio) + " |")


if __name__ == "__main__":
    main()
