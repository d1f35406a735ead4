"""Push-out rounds per contact step, where mu_k lives, and the push-out's time, on the paper's scenes.

    python benchmarks/pushout_rounds.py [--ds 0.02 0.01 0.005]

Run from a checkout; with PYTHONPATH pointing at another checkout (a worktree of an
older commit) the same script measures that code, so two push-outs compare in one run.
Per scene and ds: contact steps (steps with mu_k != 0), push-out rounds per contact
step (mean, max), the largest |Phi| at a node carrying mass of mu_k in units of ds^2
(complementarity, (suppm)), the total mass of mu_k over the run, and the seconds spent
in the push-out (one core).
"""
from __future__ import annotations

import argparse

import numpy as np

from pipeline.studies.accuracy import load_scene
from pipeline.studies.cpu import pin_one_core
from stemsolver import Simulation


def measure(name: str, ds: float) -> str:
    scene, model, base = load_scene(name)
    sim = Simulation(scene, model, base.__class__(**{**base.__dict__, "ds": ds}))
    rounds, off_boundary, mass = [], 0.0, 0.0
    for rec in sim.steps():
        if rec.mu.size and rec.mu.max() > 0:
            rounds.append(rec.pushout_iterations)
            phi = np.min([o.sdist(rec.P[1:])[0] for o in scene.obstacles], axis=0)
            off_boundary = max(off_boundary, float(np.abs(phi[rec.chi[rec.mu > 0] - 1]).max()) / ds ** 2)
            mass += float(rec.mu.sum())
    return (f"| {name} | {ds:g} | {sim.summary.status} | {len(rounds)} | {np.mean(rounds):.2f} | {max(rounds)} | "
            f"{off_boundary:.2g} | {mass:.4g} | {sim.summary.seconds['pushout']:.2f} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ds", type=float, nargs="+", default=[0.02, 0.01, 0.005])
    args = parser.parse_args()
    pin_one_core()
    print("| scene | ds | status | contact steps | rounds mean | rounds max | max abs Phi on supp mu [ds^2] "
          "| sum of mu mass | push-out [s] |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name in ("simulation1", "simulation2"):
        for ds in args.ds:
            print(measure(name, ds), flush=True)


if __name__ == "__main__":
    main()
