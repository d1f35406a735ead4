"""Property-based tests: random scenes, short runs, the invariants at every step.

A scene is 1-4 discs that neither contain the root nor touch the initial straight
stem, with random beta, kappa, clinging (gamma, delta0) and ds.  The first disc lies
across the stem's straight continuation, off its axis by at least a fifth of its
radius (every other disc is off the axis by as much: a disc centred on it meets a
stem without curvature head-on, (B), Remark 5), and the run is long enough to reach it, so that most runs touch it and none
is near the breakdown configuration (B) by construction: every run must end
``completed`` -- or in a breakdown that an independent computation on the dense rows
certifies (:meth:`conftest.DualSpy.certify`: a straight stem wedged into the corner or
the cusp between two discs, where no small push-out exists) -- with every step finite, |k| = 1, the grown part outside the obstacles
up to the push-out tolerance (Ego), (ol3), mu >= 0, and every linearised program
solved with its KKT conditions against the dense rows (:class:`conftest.DualSpy`),
so that mu lives on the linearised contact set (chik).  The fast tier runs a fixed,
derandomised sample and requires most of it to touch an obstacle; the slow tier a
larger random one.  Failing examples found here are kept below as fixed regression tests.
"""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from stemsolver import Clinging, Disc, Model, Scene, SolverOptions, StraightStem, simulate
from stemsolver.problem.stem import Stem

from tests.hard.conftest import DualSpy, check_run
from tests.stemsolver.pushout.linearised import cancelling_rows, inverse_energy_weights, least_turn

FAST = settings(max_examples=25, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow])
SLOW = settings(max_examples=300, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow])
MIN_CONTACT_SHARE = 0.8  # of the examples must push the stem out of an obstacle


@st.composite
def scenes(draw):
    """(scene, model, options) of a short random run; the first disc across the stem's path."""
    angle = draw(st.floats(np.radians(20), np.radians(160)))
    length = draw(st.floats(0.1, 0.5))
    stem = StraightStem(length, (float(np.cos(angle)), float(np.sin(angle))))
    samples = stem.sample()
    ahead, side = np.asarray(stem.direction), np.array([-stem.direction[1], stem.direction[0]])
    radius = draw(st.floats(0.1, 0.8))
    reach = draw(st.floats(0.05, 1.0))  # from the tip to the disc's boundary along the axis
    offset = radius * draw(st.floats(0.2, 0.9)) * draw(st.sampled_from([-1.0, 1.0]))
    center = (length + reach + np.sqrt(radius ** 2 - offset ** 2)) * ahead + offset * side
    discs = [Disc(tuple(float(c) for c in center), radius)]
    for _ in range(draw(st.integers(0, 3))):  # around the stem's straight continuation, where it will grow
        lateral = draw(st.floats(-1.0, 1.0))
        center = (length + draw(st.floats(0.0, 2.0))) * ahead + lateral * side
        clearance = float(np.linalg.norm(samples - center, axis=1).min())
        center = tuple(float(c) for c in center)
        radius = draw(st.floats(0.05, 0.8))
        if radius < clearance - 0.01 and abs(lateral) >= 0.2 * radius:  # off the axis too: not (B)
            discs.append(Disc(center, radius))
    gamma = draw(st.one_of(st.none(), st.floats(0.0, 10.0)))
    clinging = None if gamma is None else Clinging(gamma, draw(st.floats(0.01, 0.2)))
    model = Model(beta=draw(st.floats(0.0, 3.0)), kappa=draw(st.floats(-1.0, 2.0)), clinging=clinging)
    options = SolverOptions(ds=draw(st.sampled_from([0.01, 0.02, 0.03, 0.05])),
                            T=length + reach + draw(st.floats(0.3, 1.5)), scheme="rotation")
    return Scene(stem, tuple(discs)), model, options


def check_random_run(scene, model, options):
    """Run, check every invariant and every program's KKT conditions; the run must complete, or
    end in a breakdown (B) that the dense rows certify."""
    with pytest.MonkeyPatch.context() as patch:
        spy = DualSpy(patch)
        run = simulate(scene, model, options)
    assert run.summary.status == "completed" or (run.summary.status == "breakdown" and spy.certified), \
        run.summary.message
    check_run(run, scene, options)
    assert spy.worst() < 1e-8, "a linearised program solved off its KKT conditions"
    return run


def touched(run, options) -> bool:
    """Did a push-out have work to do (a node deeper than the tolerance before it)?"""
    return max(rec.E_before for rec in run.records) > options.pushout_tol * options.ds ** 2


def check_sample(settings_) -> None:
    """Every example of a sample holds the invariants; enough of them touch an obstacle."""
    contacts = []

    @settings_
    @given(scenes())
    def example(case):
        scene, model, options = case
        contacts.append(touched(check_random_run(scene, model, options), options))

    example()
    assert np.mean(contacts) >= MIN_CONTACT_SHARE, f"only {sum(contacts)} of {len(contacts)} examples touch a disc"


@pytest.mark.filterwarnings("error")
def test_random_scenes_hold_the_invariants():
    check_sample(FAST)


@pytest.mark.slow
@pytest.mark.filterwarnings("error")
def test_random_scenes_hold_the_invariants_many():
    check_sample(SLOW)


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
    # Found with the SQP push-out: a round moved the tip more than the contact margin off a small
    # disc, the next round's candidates no longer held it, and the two rounds alternated; the
    # candidates now keep every pair within the margin of P(t_k-).
    "small-disc-cycle": (StraightStem(0.125, (0.3153223623952687, 0.9489846193555862)),
                         (Disc((0.17504669627461839, 0.7002488524960218), 0.109375),),
                         Model(beta=0.0, kappa=2.0), 0.01, 1.625),
}


@pytest.mark.filterwarnings("error")
@pytest.mark.parametrize("name", CORNERS)
def test_concave_corner_between_overlapping_discs_completes(name):
    stem, discs, model, ds, T = CORNERS[name]
    options = SolverOptions(ds=ds, T=T, scheme="rotation")
    run = check_random_run(Scene(stem, discs), model, options)
    assert max(rec.pushout_iterations for rec in run.records) < options.pushout_max_iter


# Found by the slow search with the compiled LDP: a straight stem (kappa = beta = 0) wedged into
# the concave corner of two discs.  Its two rows at the tip are opposite (Gram eigenvalues 7e-18
# and 0.16): no rotation moves it out, the LDP is infeasible and the run ends (B), certified.
WEDGED = (StraightStem(0.5, (-0.1780, 0.9840) / np.hypot(-0.1780, 0.9840)),
          (Disc((-0.5014, 1.3655), 0.5), Disc((0.0290, 1.6369), 0.6875)))


def test_a_stem_wedged_into_a_corner_is_a_certified_breakdown():
    with pytest.MonkeyPatch.context() as patch:
        spy = DualSpy(patch)
        run = simulate(Scene(*WEDGED), Model(beta=0.0, kappa=0.0), SolverOptions(ds=0.01, T=2.0, scheme="rotation"))
    assert run.summary.status == "breakdown" and "cancel" in run.summary.message
    assert spy.certified == 1


# Found by the slow search: a straight stem heading into the corner point of two overlapping discs
# (its line tangent to the small one where it meets the large one, both at s = 0.75), and a
# neighbour where it passes 0.016 from it.  The rows at the tip cancel up to rounding (rank 2 of 4,
# singular values down to 1e-17): the Farkas LP at 1e-6 does not see it, the exact least-distance
# program has no omega that meets them, and the run ends (B), certified.
CORNER_POINTS = {
    "tangent": (Disc((0.8495522369056383, 0.8603952868344612), 0.5),
                Disc((0.1948589831991307, 0.7661788150729573), 0.25), 1.75),
    "near": (Disc((0.8453311251410436, 0.8538212947656495), 0.5),
             Disc((0.20143297526794238, 0.7619577033083624), 0.234375), 1.7421875),
}


@pytest.mark.parametrize("case", CORNER_POINTS)
def test_a_stem_heading_into_the_corner_point_of_two_discs_is_a_certified_breakdown(case):
    *discs, T = CORNER_POINTS[case]
    with pytest.MonkeyPatch.context() as patch:
        spy = DualSpy(patch)
        run = simulate(Scene(StraightStem(0.5, (np.cos(1.0), np.sin(1.0))), tuple(discs)),
                       Model(beta=0.0, kappa=0.0), SolverOptions(ds=0.01, T=T, scheme="rotation"))
    assert run.summary.status == "breakdown" and "cancel" in run.summary.message
    assert spy.certified == 1


def test_the_breakdown_certificates_tell_a_jam_from_a_contact():
    """Farkas and the least turn on programs whose answers are known in closed form."""
    iterate = Stem(np.tile([0.0, 1.0], (10, 1)), np.full(10, 0.1), 0.1, np.inf)
    a = np.linspace(1.0, 0.1, 10) * 0.1  # one row: the lever of each segment times its length
    assert cancelling_rows(np.array([a, -a]), np.array([1e-3, 1e-3]))       # opposite, both asking: a jam
    assert not cancelling_rows(np.array([a, -a]), np.array([1e-3, -1e-3]))  # opposite, one satisfied: no jam
    assert not cancelling_rows(np.array([a, 0.5 * a]), np.array([1e-3, 1e-3]))
    model = Model(beta=0.0)
    weights = inverse_energy_weights(iterate, model, a)
    exact = np.abs(np.cumsum(weights * 1e-3 / (a @ weights) * iterate.lengths)).max()  # y = b / |a|^2_{D^-1}
    assert least_turn(iterate, model, a[None], np.array([1e-3])) == pytest.approx(exact, rel=1e-6)
