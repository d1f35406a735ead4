"""Property-based tests: random scenes, short runs, the invariants at every step.

A scene is 1-4 discs that neither contain the root nor touch the initial straight
stem, with random beta, kappa, clinging (gamma, delta0) and ds.  Every run must
end ``completed``, ``breakdown`` or ``failed`` with every step finite, |k| = 1,
the grown part outside the obstacles up to the push-out tolerance (Ego), (ol3),
mu >= 0, and every dual solved with its KKT conditions, so that mu lives on the
linearised contact set (chik).  The fast tier runs a fixed, derandomised sample;
the slow tier a larger random one.  Failing examples found here are kept below
as fixed regression tests.
"""
from __future__ import annotations

import numpy as np
import pytest
from conftest import DualSpy, check_run
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from stemsolver import Clinging, Disc, Model, Scene, SolverOptions, StraightStem, simulate

FAST = settings(max_examples=25, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow])
SLOW = settings(max_examples=300, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow])


@st.composite
def scenes(draw):
    """(scene, model, options) of a short random run; discs ahead of the stem, so that most runs touch one."""
    angle = draw(st.floats(np.radians(20), np.radians(160)))
    length = draw(st.floats(0.1, 0.5))
    stem = StraightStem(length, (float(np.cos(angle)), float(np.sin(angle))))
    samples = stem.sample()
    ahead, side = np.asarray(stem.direction), np.array([-stem.direction[1], stem.direction[0]])
    discs = []
    for _ in range(draw(st.integers(1, 4))):  # around the stem's straight continuation, where it will grow
        center = (length + draw(st.floats(0.0, 2.0))) * ahead + draw(st.floats(-1.0, 1.0)) * side
        clearance = float(np.linalg.norm(samples - center, axis=1).min())
        center = tuple(float(c) for c in center)
        radius = draw(st.floats(0.05, 0.8))
        if radius < clearance - 0.01:
            discs.append(Disc(center, radius))
    gamma = draw(st.one_of(st.none(), st.floats(0.0, 10.0)))
    clinging = None if gamma is None else Clinging(gamma, draw(st.floats(0.01, 0.2)))
    model = Model(beta=draw(st.floats(0.0, 3.0)), kappa=draw(st.floats(-1.0, 2.0)), clinging=clinging)
    options = SolverOptions(ds=draw(st.sampled_from([0.01, 0.02, 0.03, 0.05])), T=length + draw(st.floats(0.5, 2.5)),
                            scheme="rotation")
    return Scene(stem, tuple(discs)), model, options


def check_random_run(scene, model, options):
    with pytest.MonkeyPatch.context() as patch:
        spy = DualSpy(patch)
        run = simulate(scene, model, options)
    check_run(run, scene, options)
    assert spy.worst() < 1e-8, "a dual solved off its KKT conditions"
    if run.summary.status == "breakdown":
        assert run.summary.breakdown is not None and "(B)" in run.summary.message or "rounds" in run.summary.message
    return run


@pytest.mark.filterwarnings("error")
@FAST
@given(scenes())
def test_random_scenes_hold_the_invariants(case):
    check_random_run(*case)


@pytest.mark.slow
@pytest.mark.filterwarnings("error")
@SLOW
@given(scenes())
def test_random_scenes_hold_the_invariants_many(case):
    check_random_run(*case)


# Found by the search above: overlapping discs whose concave corner the stem grows into.
# With one constraint per node (its nearest obstacle) the push-out alternated between the
# two boundaries, E fell only linearly and the iteration cap declared a false breakdown;
# a constraint per (node, obstacle) within the margin removes both depths at once.
CORNERS = {
    "two-discs": (StraightStem(0.2794363343331775, (0.3886878842763505, 0.921369485394852)),
                  (Disc((0.36762337606805756, 1.850812556095968), 0.49060753458739464),
                   Disc((0.148177437689119, 1.3867171145383868), 0.1164768143425807)),
                  Model(beta=1e-09, kappa=1.8792384437323006), 0.02, 1.555376662312237),
    "wedge": (StraightStem(0.1, (0.8684154257533917, 0.4958373204122048)),
              (Disc((0.9231908045449262, 0.642264563956665), 0.5915459254468892),
               Disc((0.4152746551605786, 0.9182870018746881), 0.5187987599108173)),
              Model(beta=1.0902350803282257, kappa=1.9984518738083996), 0.01, 0.6),
    "four-discs-vine": (StraightStem(0.43075830200144594, (-0.7507711229101296, 0.6605624277873084)),
                        (Disc((-1.7877798805200733, 1.091334419724992), 0.05),
                         Disc((-1.4337918790572428, 0.6877605262291668), 0.6879016745922382),
                         Disc((-1.7547731718075121, 1.543928890195154), 0.6879016745922382),
                         Disc((-1.295153326127135, 1.8348662395143545), 0.7748913340831516)),
                        Model(beta=2.192079287962449, kappa=-1.0, clinging=Clinging(0.5, 0.036316732423926315)),
                        0.03, 2.3623550823599984),
}


@pytest.mark.filterwarnings("error")
@pytest.mark.parametrize("name", CORNERS)
def test_concave_corner_between_overlapping_discs_completes(name):
    stem, discs, model, ds, T = CORNERS[name]
    options = SolverOptions(ds=ds, T=T, scheme="rotation")
    run = check_random_run(Scene(stem, discs), model, options)
    assert run.summary.status == "completed"
    assert max(rec.pushout_iterations for rec in run.records) < options.pushout_max_iter
