"""The push-out moves the stem exactly when it must, and leaves no node inside.

Any correct push-out (pig) is the least-energy rotation that puts the grown part
outside: where the stem after the regular step is already outside (up to the
tolerance) that rotation is zero, so omega_k = 0 and mu_k = 0; where it is inside,
omega_k != 0 and mu_k has positive mass (mubo), and afterwards no node is deeper
than pushout_tol * ds^2 (Ego), (ol3).  The depth is measured with each obstacle's
own sdist at every node, not with the solver's broad-phase query: a node the broad
phase misses counts.  On the paper's scenes and on shapes with flat faces and corners.
"""
from __future__ import annotations

import numpy as np
import pytest

from stemsolver import Box, Capsule, Disc, HalfPlane, Model, Scene, SolverOptions, StraightStem, Union, simulate
from stemsolver.problem.paper import SIM1_LEFT, simulation1

from tests.stemsolver.paper_scenes import SIM2_DISCS, run_simulation1, run_simulation2

DS = 0.02
SQUARE = Box((0.55, 1.1), (0.25, 0.25))
SHAPES = {
    "wall": (HalfPlane((0.6, 0.0), (-1.0, 0.0)),),  # the tilted stem grows into a wall, is lifted along it
    "corner_and_branch": (SQUARE, Capsule((-0.6, 2.2), (0.4, 2.0), 0.1)),  # a square's corner, a branch
    "union": (Union((SQUARE, HalfPlane((0.9, 0.0), (-1.0, 0.0)))),),
}


def scenario(name: str):
    """(run, obstacles) of a paper scene at ds = 0.02, or of a tilted tree stem among SHAPES[name]."""
    if name == "simulation1":
        return run_simulation1(SIM1_LEFT, DS), simulation1(SIM1_LEFT)[0].obstacles
    if name.startswith("gamma"):
        return run_simulation2(float(name[len("gamma"):]), DS), SIM2_DISCS
    scene = Scene(StraightStem(0.3, (1.0, 1.0)), SHAPES[name])
    return simulate(scene, Model(beta=0.5, kappa=1.0), SolverOptions(ds=DS, T=3.0)), SHAPES[name]


@pytest.mark.parametrize("name", ["simulation1", "gamma7", "gamma4", *SHAPES])
def test_no_node_deeper_than_the_tolerance_after_any_push_out(name):
    run, obstacles = scenario(name)
    assert run.summary.status == "completed", run.summary.message
    tol = SolverOptions().pushout_tol * DS ** 2
    for rec in run.records[1:]:
        depth = -min(o.sdist(rec.P[1:])[0].min() for o in obstacles)
        assert depth <= tol, f"step {rec.step}: a node {depth:.3g} deep"
        if rec.E_before <= tol:
            assert not np.any(rec.omega) and not np.any(rec.mu), f"step {rec.step}: rotated although outside"
        else:
            assert np.any(rec.omega) and rec.mu_mass > 0, f"step {rec.step}: inside, yet not pushed"
    assert max(rec.E_before for rec in run.records) > 10 * tol, \
        "the regular step and the growth did push the stem into the obstacles"
