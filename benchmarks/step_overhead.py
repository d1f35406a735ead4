"""Where a run's time goes outside the solver's two operators (issue 21, item 3).

    python benchmarks/step_overhead.py [--baseline DIR] [--repeat 5] [--ds 0.005] [--T 12]

Runs ``python -m pipeline +experiment=two_obstacles solver.ds=DS solver.T=T recording=off``
as a whole process ``--repeat`` times for this tree (and for ``DIR``, a checkout of an
earlier commit, interleaved with it), each into a new folder, and reads its
``summary.json``:

- *solve*: ``seconds_regular + seconds_pushout``, the two operators;
- *setup*: ``seconds_setup``, the start of the run up to its first step (the scene
  built and checked, the kernels loaded from the cache, the outputs opened; a
  baseline without the column counts it in *rest*);
- *rest*: ``seconds_total`` less the two: the per-step records, the table rows and
  flushes, the sinks and the per-step Python, and the close;
- *rest / solve*, and *rest* per step in microseconds.

Medians over the repeats; wall times of the run's own clock (the machine is shared,
so the load is printed).
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parents[1]


def one_run(tree: Path, ds: float, T: float) -> dict:
    """The summary row of one run of two_obstacles from the tree ``tree``."""
    with tempfile.TemporaryDirectory() as out:
        args = [sys.executable, "-m", "pipeline", "+experiment=two_obstacles", f"solver.ds={ds}", f"solver.T={T}",
                "recording=off", f"hydra.run.dir={out}/run"]
        env = dict(os.environ, PYTHONPATH=str(tree), OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
        subprocess.run(args, env=env, cwd=out, check=True, capture_output=True)
        return json.loads((Path(out) / "run" / "summary.json").read_text())


def figures(row: dict) -> dict[str, float]:
    solve = row["seconds_regular"] + row["seconds_pushout"]
    setup = row.get("seconds_setup", 0.0)
    rest = row["seconds_total"] - setup - solve
    return {"solve [s]": solve, "setup [s]": setup, "rest [s]": rest, "rest / solve": rest / solve,
            "rest per step [us]": rest / row["steps"] * 1e6}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", type=Path, help="a checkout of the code to compare with")
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--ds", type=float, default=0.005)
    parser.add_argument("--T", type=float, default=12.0)
    args = parser.parse_args()
    trees = {"this code": HERE} | ({"baseline": args.baseline.resolve()} if args.baseline else {})
    load = os.getloadavg()[0]
    for tree in trees.values():  # a warm-up run: the kernels into the cache
        one_run(tree, 0.05, 1.0)
    rows = {name: [] for name in trees}
    for _ in range(args.repeat):
        for name, tree in trees.items():
            rows[name].append(figures(one_run(tree, args.ds, args.T)))
    print(f"two_obstacles, ds {args.ds}, T {args.T}, recording=off; median of {args.repeat} whole processes; "
          f"1-min load average {load:.1f} before, {os.getloadavg()[0]:.1f} after\n")
    columns = list(rows["this code"][0])
    print("| tree | " + " | ".join(columns) + " |")
    print("|---" * (len(columns) + 1) + "|")
    for name, runs in rows.items():
        cells = [f"{np.median([run[c] for run in runs]):.4g}" for c in columns]
        print(f"| {name} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
