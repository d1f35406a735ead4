"""Acceptance: the outcomes of the paper's Section 7, measured by :mod:`stemsolver.run.outcomes`.

Simulation 1 (final time 4): with the disc at (1.2, 1.5) the tip touches the disc,
slides right along it, and the stem passes it on the right, curving
counter-clockwise around it (a left turn, pass_turn > 0); with the disc at
(1.25, 1.5) the tip only grazes the disc for a few steps near t = 1.55, is
deflected left, and the stem passes on the left, curving clockwise (a right
turn).  The paper's "bends to the left" / "to the right" is the direction of the
turn, not the side passed.  The switch between the two lies in (1.20, 1.25).

Simulation 2 (final time 9): gamma = 7 curls around the small disc; gamma = 4
fails the small disc and curls around the large one; gamma = 3 clings to neither.
"""
from __future__ import annotations

import pytest

from stemsolver.run.outcomes import outcome_measures
from stemsolver.problem.paper import SIM1_LEFT as LEFT_CENTRE, SIM1_RIGHT as RIGHT_CENTRE, simulation1

from tests.stemsolver.paper_scenes import SIM2_DISCS, run_simulation1, run_simulation2

SWITCH_WIDTH = 5e-4


def simulation1_outcome(cx: float, ds: float) -> dict:
    run = run_simulation1(cx, ds)
    assert run.summary.status == "completed", run.summary.message
    return outcome_measures(run.records[-1].P, simulation1(cx)[0].obstacles)


def check_simulation1(ds: float) -> None:
    first, second = simulation1_outcome(LEFT_CENTRE, ds), simulation1_outcome(RIGHT_CENTRE, ds)
    assert (first["pass_side_0"], second["pass_side_0"]) == ("right", "left")
    assert first["pass_turn_0"] > 0 > second["pass_turn_0"], "turns left, then right, as the paper says"


def switching_centre(ds: float) -> float:
    """Bisection on the disc's x-centre for the change of pass side, to SWITCH_WIDTH.

    The switch is where the tip meets the disc head-on with a straight free part, the
    breakdown configuration (B): a centre close enough to it stops with ``breakdown``
    (no small push-out, or the push-out's convergence stalls), which locates the switch."""
    lo, hi = LEFT_CENTRE, RIGHT_CENTRE
    while hi - lo > SWITCH_WIDTH:
        mid = 0.5 * (lo + hi)
        run = run_simulation1(mid, ds)
        if run.summary.status == "breakdown":
            return mid
        assert run.summary.status == "completed", run.summary.message
        side = outcome_measures(run.records[-1].P, simulation1(mid)[0].obstacles)["pass_side_0"]
        lo, hi = (mid, hi) if side == "right" else (lo, mid)
    return 0.5 * (lo + hi)


def check_simulation2(ds: float) -> None:
    outcomes = {}
    for gamma in (7.0, 4.0, 3.0):
        run = run_simulation2(gamma, ds)
        assert run.summary.status == "completed", run.summary.message
        outcomes[gamma] = outcome_measures(run.records[-1].P, SIM2_DISCS)
    assert outcomes[7.0]["curls_0"] and not outcomes[7.0]["clings_1"]
    assert not outcomes[4.0]["clings_0"] and outcomes[4.0]["curls_1"]
    assert not outcomes[3.0]["clings_0"] and not outcomes[3.0]["clings_1"]


SLOW = pytest.mark.slow


@pytest.mark.parametrize("ds", [0.02, 0.01, pytest.param(0.005, marks=SLOW)])
def test_simulation1_opposite_outcomes(ds):
    check_simulation1(ds)


@pytest.mark.parametrize("ds", [0.02, 0.01])
def test_simulation1_switch_lies_between_the_paper_centres(ds):
    assert LEFT_CENTRE < switching_centre(ds) < RIGHT_CENTRE


@pytest.mark.parametrize("ds", [0.02, pytest.param(0.01, marks=SLOW), pytest.param(0.005, marks=SLOW)])
def test_simulation2_outcomes(ds):
    check_simulation2(ds)
