"""Cost of the 3D model: per step against N, and against the 2D solver on the same planar scene.

    python benchmarks/cost_3d.py [--repeats R]

Whole runs of the solver (no recording), on one core with single-threaded BLAS.
Table 1: the 3D experiments ``vine_branch_3d`` (clinging, a coil in contact
along its length) and ``stem_ball_3d`` (a tree stem, a few contacts) at three
resolutions; time per step of the regular step (41) and of the push-out (pig),
and per node update (seconds over the sum of the nodes of every step): a
constant column is O(N) per step.  Table 2: the paper's Simulation 2
(``two_obstacles``, gamma = 7, T = 8) in 2D and lifted to the vertical plane
(x, z) of space, which the solver runs as a 3D problem with the same curve
(tests/stemsolver/run/test_planar.py); the ratio is the price of the third dimension.
Times are medians over the repeats; the first line names the machine and its
1-minute load average before and after (the machine may be shared).
"""
from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time

import numpy as np

from pipeline.config.build import build
from pipeline.studies.reference import compose_config
from pipeline.studies.cpu import pin_one_core
from stemsolver import Simulation

RESOLUTIONS = (0.02, 0.01, 0.005)
EXPERIMENTS_3D = ("vine_branch_3d", "stem_ball_3d")
PLANAR = ("+experiment=two_obstacles", "model.gamma=7")
LIFTED = ("scene.stem.direction=[0,0,1]", "scene.obstacles.0.center=[0.1,0,1.5]",
          "scene.obstacles.1.center=[0.6,0,4]")


def timed_run(overrides: tuple[str, ...], repeats: int) -> dict[str, float]:
    """Median wall seconds of a whole run, its phases, and its steps and node updates."""
    with tempfile.TemporaryDirectory() as out:
        scene, model, options = build(compose_config([*overrides, "recording=off"], out))
    walls, phases = [], []
    for _ in range(repeats):
        sim = Simulation(scene, model, options)
        clock = time.perf_counter()
        sizes = [len(record.P) - 1 for record in sim.steps()]
        walls.append(time.perf_counter() - clock)
        phases.append(sim.summary.seconds)
        assert sim.summary.status == "completed", sim.summary.message
    best = int(np.argsort(walls)[len(walls) // 2])
    return {"wall": walls[best], **phases[best], "steps": sim.summary.steps, "nodes": sum(sizes), "N": sizes[-1]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    pin_one_core()
    load = os.getloadavg()[0]
    print(f"{os.cpu_count()} cores, {platform.processor() or platform.machine()}, Python {platform.python_version()}; "
          f"load before {load:.1f}\n")
    print("| experiment | ds | N (final) | steps | regular [ms/step] | push-out [ms/step] "
          "| regular [ns/node] | push-out [ns/node] |")
    print("|---|---|---|---|---|---|---|---|")
    for name in EXPERIMENTS_3D:
        for ds in RESOLUTIONS:
            r = timed_run((f"+experiment={name}", f"solver.ds={ds}"), args.repeats)
            print(f"| {name} | {ds} | {r['N']} | {r['steps']} | {r['regular'] / r['steps'] * 1e3:.3f} "
                  f"| {r['pushout'] / r['steps'] * 1e3:.3f} | {r['regular'] / r['nodes'] * 1e9:.0f} "
                  f"| {r['pushout'] / r['nodes'] * 1e9:.0f} |")
    print("\n| Simulation 2, ds | N (final) | 2D [ms/step] | 3D [ms/step] | 3D / 2D | regular 3D / 2D "
          "| push-out 3D / 2D |")
    print("|---|---|---|---|---|---|---|")
    for ds in RESOLUTIONS:
        flat = timed_run((*PLANAR, f"solver.ds={ds}"), args.repeats)
        space = timed_run((*PLANAR, *LIFTED, f"solver.ds={ds}"), args.repeats)
        print(f"| {ds} | {flat['N']} | {flat['wall'] / flat['steps'] * 1e3:.3f} "
              f"| {space['wall'] / space['steps'] * 1e3:.3f} | {space['wall'] / flat['wall']:.2f} "
              f"| {space['regular'] / flat['regular']:.2f} | {space['pushout'] / flat['pushout']:.2f} |")


if __name__ == "__main__":
    main()
