"""Cost of one step against N: the regular step (41) and the push-out (pig) timed apart.

    python benchmarks/cost_per_step.py [--repeats R] [--scheme NAME]

The state is the Simulation 2 vine (gamma = 7) at t = 5, curled around the small
disc: one run at ds = 0.005 gives the curve, which is resampled (tangent angle
at equal arc length) onto N = 250 ... 8000 segments.  From that state each
repeat makes one step dt = ds: the scheme's regular step with growth, then the
push-out of the grown part.  Times are medians over the repeats, on one core
with single-threaded BLAS, and are given per node update (seconds / N): a
constant column means O(N) per step.  The last table is the push-out's share of
a whole Simulation 2 run (T = 5) at three resolutions.
"""
from __future__ import annotations

import argparse
import copy
import dataclasses
import time

import numpy as np

from pipeline.study import load_scene, pin_one_core, run
from stemsolver import Simulation
from stemsolver.stem import Stem

SIZES = (250, 500, 1000, 2000, 4000, 8000)
SHARE_DS = (0.01, 0.005, 0.0025)


def resampled(P: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Unit tangents and parameter lengths of n equal segments along the polygon P."""
    seg = np.diff(P, axis=0)
    s = np.concatenate(([0.0], np.cumsum(np.linalg.norm(seg, axis=1))))
    angle = np.unwrap(np.arctan2(seg[:, 1], seg[:, 0]))
    h = np.full(n, s[-1] / n)
    mid = (np.arange(n) + 0.5) * h[0]
    theta = np.interp(mid, (s[:-1] + s[1:]) / 2, angle)
    return np.column_stack((np.cos(theta), np.sin(theta))), h


def time_step(sim: Simulation, state: Stem, dt: float, repeats: int) -> tuple[float, float, int]:
    """Median seconds of the regular step and of the push-out from ``state``, and push-out rounds."""
    regular, pushout = [], []
    for _ in range(repeats):
        stem = copy.copy(state)
        clock = time.perf_counter()
        sim.scheme.advance(stem, sim.growth, stem.t + dt)
        middle = time.perf_counter()
        out = sim.push_out(stem)
        regular.append(middle - clock)
        pushout.append(time.perf_counter() - middle)
    return float(np.median(regular)), float(np.median(pushout)), out.iterations


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=21)
    parser.add_argument("--scheme", default="rotation")
    args = parser.parse_args()
    pin_one_core()
    scene, model, base = load_scene("simulation2")
    curve = run(scene, model, dataclasses.replace(base, ds=0.005, scheme=args.scheme)).last.P
    print(f"scheme {args.scheme}; Simulation 2 state at t = {base.T}, one step dt = ds\n")
    print("| N | regular [ms] | push-out [ms] | rounds | regular [ns/node] | push-out [ns/node] |")
    print("|---|---|---|---|---|---|")
    for n in SIZES:
        k, h = resampled(curve, n)
        options = dataclasses.replace(base, ds=h[0], scheme=args.scheme, T=base.T + 2 * h[0])
        sim = Simulation(scene, model, options)
        state = Stem(k, h, h[0], model.alpha)
        reg, push, rounds = time_step(sim, state, h[0], args.repeats)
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


if __name__ == "__main__":
    main()
