"""Cost of one step against N: the regular step (41) and the push-out (pig) timed apart.

    python benchmarks/cost_per_step.py [--repeats R] [--scheme NAME] [--no-fine]

The state is the Simulation 2 vine (gamma = 7) at t = 5, curled around the small
disc: one run at ds = 0.005 gives the curve, which is resampled (tangent angle
at equal arc length) onto N = 250 ... 8000 segments.  From that state each
repeat makes one step dt = ds (``Simulation.step()`` from that state: the
scheme's regular step with growth, then the push-out of the grown part, each
timed in the step's record).  Times are medians over the repeats, on one core
with single-threaded BLAS, and are given per node update (seconds / N): a
constant column means O(N) per step.  The second table is the push-out's share
of a whole Simulation 2 run (T = 5) at three resolutions.  The last is the whole
fine-grid run (the hard case ``fine_grid``: Simulation 2 at ds = 1e-3, 7900
steps, its own scheme): the median per node of the regular step, and per node
and round of the push-out (steps that solve a dual), over 1000 < N <= 4000 and
N > 4000, and their ratio (about 1 for O(N) per step; the slow test of the
catalogue checks the same on the work counters, which no load can disturb).
"""
from __future__ import annotations

import argparse
import dataclasses
import tempfile
import time

import numpy as np

from stemsolver import Simulation

try:
    from stemsolver.geometry.curves import arc_length
    from stemsolver.problem.stem import Stem
except ImportError:  # a baseline of the flat layout, measured by benchmarks/targets.py
    from stemsolver.curves import arc_length
    from stemsolver.stem import Stem

SIZES = (250, 500, 1000, 2000, 4000, 8000)
SHARE_DS = (0.01, 0.005, 0.0025)


def resampled(P: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Unit tangents and parameter lengths of n equal segments along the polygon P."""
    seg = np.diff(P, axis=0)
    s = arc_length(P)
    angle = np.unwrap(np.arctan2(seg[:, 1], seg[:, 0]))
    h = np.full(n, s[-1] / n)
    mid = (np.arange(n) + 0.5) * h[0]
    theta = np.interp(mid, (s[:-1] + s[1:]) / 2, angle)
    return np.column_stack((np.cos(theta), np.sin(theta))), h


def time_step(scene, model, options, k: np.ndarray, h: np.ndarray, repeats: int) -> tuple[float, float, int]:
    """Median seconds of the regular step and of the push-out of one step from the state (k, h),
    and its push-out rounds."""
    regular, pushout = [], []
    for _ in range(repeats):
        record = Simulation(scene, model, options, start=Stem(k, h, h[0], model.alpha)).step()
        regular.append(record.seconds["regular"])
        pushout.append(record.seconds["pushout"])
    return float(np.median(regular)), float(np.median(pushout)), record.pushout_iterations


def fine_grid() -> str:
    """The table row of the fine-grid run: per-node medians over 1000 < N <= 4000 and N > 4000."""
    from pipeline.config.build import build  # the pipeline where it is used: targets.py imports resampled alone
    from pipeline.studies.reference import compose_config

    with tempfile.TemporaryDirectory() as out:
        scene, model, options = build(compose_config(["+experiment=hard/fine_grid", "recording=off"], out))
    sim = Simulation(scene, model, options)
    clock = time.perf_counter()
    steps = [(len(rec.P) - 1, rec.pushout_iterations, rec.seconds["regular"], rec.seconds["pushout"])
             for rec in sim.steps() if rec.step > 0]
    wall = time.perf_counter() - clock
    n, rounds, regular, pushout = map(np.array, zip(*steps))
    regular, pushout = regular / n, pushout / (n * np.maximum(rounds, 1))
    low, high = (n > 1000) & (n <= 4000), n > 4000
    cells = []
    for cost, steps in ((regular, n > 0), (pushout, rounds > 0)):
        lo, hi = np.median(cost[low & steps]), np.median(cost[high & steps])
        cells += [f"{lo * 1e9:.0f}", f"{hi * 1e9:.0f}", f"{hi / lo:.2f}"]
    return f"| {options.ds:g} | {sim.summary.steps} | {wall:.2f} | " + " | ".join(cells) + " |"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=21)
    parser.add_argument("--scheme", default="rotation")
    parser.add_argument("--no-fine", action="store_true", help="skip the fine-grid run")
    args = parser.parse_args()
    from pipeline.studies.accuracy import load_scene, run
    from pipeline.studies.cpu import pin_one_core

    pin_one_core()
    scene, model, base = load_scene("simulation2")
    curve = run(scene, model, dataclasses.replace(base, ds=0.005, scheme=args.scheme)).last.P
    print(f"scheme {args.scheme}; Simulation 2 state at t = {base.T}, one step dt = ds\n")
    print("| N | regular [ms] | push-out [ms] | rounds | regular [ns/node] | push-out [ns/node] |")
    print("|---|---|---|---|---|---|")
    for n in SIZES:
        k, h = resampled(curve, n)
        options = dataclasses.replace(base, ds=h[0], scheme=args.scheme, T=float(h.sum()) + 2 * h[0])
        reg, push, rounds = time_step(scene, model, options, k, h, args.repeats)
        print(f"| {n} | {reg * 1e3:.3f} | {push * 1e3:.3f} | {rounds} | {reg / n * 1e9:.0f} | {push / n * 1e9:.0f} |")
    print("\n| ds | steps | wall [s] | regular [s] | push-out [s] | push-out share |")
    print("|---|---|---|---|---|---|")
    for ds in SHARE_DS:
        sim = Simulation(scene, model, dataclasses.replace(base, ds=ds, scheme=args.scheme))
        clock = time.perf_counter()
        for _ in sim.steps():
            pass
        wall = time.perf_counter() - clock
        sec = sim.summary.seconds
        print(f"| {ds:g} | {sim.summary.steps} | {wall:.2f} | {sec['regular']:.2f} | {sec['pushout']:.2f} | "
              f"{sec['pushout'] / wall:.0%} |")
    if not args.no_fine:
        print("\n| fine grid, ds | steps | wall [s] | regular [ns/node], 1000 < N <= 4000 | N > 4000 | ratio "
              "| push-out [ns/node/round], 1000 < N <= 4000 | N > 4000 | ratio |")
        print("|---|---|---|---|---|---|---|---|---|")
        print(fine_grid())


if __name__ == "__main__":
    main()
