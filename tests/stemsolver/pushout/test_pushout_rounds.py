"""The parts of a push-out round, each against its definition, and the breakdown it reports.

- The iterate of a round (``iterate``: one pass for the turned tangents, the nodes, the
  step and reach; ``rows``: the rows of the linearisation) against (pig) by numpy and
  scipy's rotations, the rows at the iterate by ``linearise`` and by the planar identity
  C_j n = P_j x n, and the pairs of the broad phase at an iterate against the distance
  field's own query.
- The largest turn |int_0^s omega| over the grown part (the quantity of the trust
  region and of the discrete (B) test against Lemma 3, (omes)) against numpy's
  cumulative sums, for rotations that change sign along the stem.
- The trust region: a step that turns a tangent by more than TRUST_TURN is scaled to
  exactly TRUST_TURN; when the iterate penetrates and the scaled step carries it out,
  it is cut further, by bisection, to where the stem reaches the boundary: outside up
  to tol, and inside for any smaller fraction.  The stems turned by a step are built
  here by (pig) (``tests/stemsolver/pushout/pushout_oracle.py``) and measured with the obstacle's own sdist.
- The first iterate: the last push-out's omega_k times e^{-beta dt}, zeros on the segments grown
  since; it is taken when every pair active at the last push-out is a candidate now (a cold start
  otherwise), scaled into the trust region as a step from omega = 0 is: in the wound part of a soft
  vine at ds 0.02 the last omega_k turns the stem by 0.25-0.35 rad, and every such push-out still
  starts from it and meets the KKT conditions.
- A push-out stopped before the KKT conditions (pushout_max_iter) is a breakdown that
  names the deepest node of its last iterate, its arc length, its point P(omega) by
  (pig) and its depth (Ego), all computed here; one whose rotation is out of proportion
  to the depth (Lemma 3) names the deepest node of P(t_k-) and the norm of its row, from
  the dense rows of ``tests/stemsolver/pushout/linearised.py``.
- The tolerance of (Ego) is pushout_tol * ds^2, at two resolutions; the push-out's Phi
  at the nodes is each node's nearest obstacle's sdist (inf off the candidates); a
  push-out with nothing inside runs no round and hands out no program.
"""
from __future__ import annotations

import copy
import dataclasses
import re

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from stemsolver import Disc, HalfPlane, Model, Simulation, SolverOptions, simulate
from stemsolver.shapes.field import DistanceField
from stemsolver.shapes.field import block_bounds, bounded_pairs
from stemsolver.shapes import BLOCK
from stemsolver.pushout import sqp
from stemsolver.run import solver
from stemsolver.pushout.sqp import (SOLVED, TRUST_TURN, PushOut, first_iterate, iterate, kkt, largest_turn, limit,
                                    no_turns, proposal, rows, warm_start, within_trust_region)
from stemsolver.problem.paper import simulation2
from stemsolver.problem.stem import Stem

from tests.stemsolver.pushout.linearised import dense_rows, inverse_energy_weights, least_turn
from tests.stemsolver.pushout.rows import linearise
from tests.stemsolver.pushout.pushout_oracle import exact_nodes

DS = 0.02
TOL = 1e-3 * DS ** 2  # the default pushout_tol * ds^2


def vertical_stem(n: int = 50) -> Stem:
    """A straight vertical stem of n segments of length DS from the origin."""
    return Stem(np.tile([0.0, 1.0], (n, 1)), np.full(n, DS), DS)


def turns_of(omega: np.ndarray, ell: np.ndarray) -> np.ndarray:
    """|int_0^s omega| at every segment's middle and at the tip."""
    turn = omega * ell[:, None]
    total = np.cumsum(turn, axis=0)
    return np.linalg.norm(np.concatenate((total - turn / 2, total[-1:])), axis=1)


@pytest.mark.parametrize("r", [1, 3], ids=["plane", "space"])
def test_the_largest_turn_is_the_largest_cumulative_rotation_along_the_stem(r):
    rng = np.random.default_rng(7)
    ell = rng.uniform(0.5, 1.0, 40) * DS
    s = np.cumsum(ell)
    # turning one way on the first half and back on the second: the largest turn is mid-stem, not at the tip
    omega = np.cos(2 * np.pi * s / s[-1])[:, None] * rng.uniform(0.5, 1.5, (1, r)) + rng.normal(0, 0.1, (40, r))
    expected = turns_of(omega, ell)
    assert expected.argmax() < 39, "the test wants a largest turn away from the tip"
    assert largest_turn(omega, ell) == pytest.approx(expected.max(), rel=1e-12)
    tip_only = omega.copy()
    tip_only[:20] = 0.0  # rotating the free end only: now the tip turns most
    assert largest_turn(tip_only, ell) == pytest.approx(turns_of(tip_only, ell).max(), rel=1e-12)
    steady = np.tile(rng.uniform(0.5, 1.5, (1, r)), (40, 1))  # turning one way all along: the tip turns most
    assert turns_of(steady, ell).argmax() == 40
    assert largest_turn(steady, ell) == pytest.approx(turns_of(steady, ell)[40], rel=1e-12)
    assert largest_turn(np.zeros((40, r)), ell) == 0.0
    k0 = np.tile([0.0, 1.0] if r == 1 else [0.0, 0.0, 1.0], (40, 1))
    for case in (omega, tip_only, steady, -steady, np.zeros((40, r))):  # the iterate's own: the same number
        it = iterate(k0, k0[-1].copy(), ell, case, np.zeros((41, k0.shape[1])), no_turns(40))
        assert it.turn == largest_turn(case, ell)


@pytest.mark.parametrize("r", [1, 3], ids=["plane", "space"])
def test_a_round_s_proposal_is_its_whole_step_with_the_largest_turns_of_target_and_step(r):
    """``proposal``: omega + (target - omega), and the largest turns of the target (the breakdown test)
    and of the step (the trust region), against the cumulative rotations summed by numpy; once with
    the largest turn mid-stem and once at the tip."""
    rng = np.random.default_rng(11)
    ell = rng.uniform(0.5, 1.0, 40) * DS
    s = np.cumsum(ell)
    omega = rng.normal(0, 1.0, (40, r))
    for target in (np.cos(2 * np.pi * s / s[-1])[:, None] * rng.uniform(0.5, 1.5, (1, r)),
                   np.tile(rng.uniform(0.5, 1.5, (1, r)), (40, 1)) + omega):
        moved, turn_target, turn_step = proposal(omega, target, ell)
        np.testing.assert_array_equal(moved, omega + (target - omega))
        assert turn_target == pytest.approx(turns_of(target, ell).max(), rel=1e-12)
        assert turn_step == pytest.approx(turns_of(target - omega, ell).max(), rel=1e-12)
        assert turn_step == largest_turn(target - omega, ell)
    assert turns_of(target - omega, ell).argmax() == 40  # the second step turns most at the tip


@pytest.mark.parametrize("n", [7, BLOCK, 3 * BLOCK + 5])
@pytest.mark.parametrize("dim", [2, 3])
def test_the_iterate_is_the_stem_turned_by_pig_with_its_rows_and_step(dim, n):
    rng = np.random.default_rng(n + dim)
    k0 = rng.normal(size=(n, dim))
    k0 /= np.linalg.norm(k0, axis=1, keepdims=True)
    ell = rng.uniform(0.5, 1.0, n) * DS
    r = 1 if dim == 2 else 3
    omega = rng.normal(0, 3.0, (n, r))
    last = rng.normal(0, 0.1, (n + 1, dim))
    it = iterate(k0, k0[-1].copy(), ell, omega, last, no_turns(n))
    k, k_ext, P, step = it.k, it.k_ext, it.P, it.step
    assert it.turn == largest_turn(omega, ell)  # turns of 3 rad a unit of length: the library's sines
    C, D = rows(it, ell, omega)
    expected = exact_nodes(k0, ell, omega[:, 0] if dim == 2 else omega)
    np.testing.assert_allclose(P, expected, rtol=0, atol=1e-14)
    np.testing.assert_allclose(np.linalg.norm(k, axis=1), 1.0, rtol=0, atol=1e-15)
    np.testing.assert_allclose(ell[:, None] * k, np.diff(P, axis=0), rtol=0, atol=1e-15)
    # the extension turns with the whole integral of omega
    total = (omega * ell[:, None]).sum(axis=0)
    if dim == 2:
        c, s_ = np.cos(total[0]), np.sin(total[0])
        turned_ext = np.array([c * k0[-1, 0] - s_ * k0[-1, 1], s_ * k0[-1, 0] + c * k0[-1, 1]])
    else:
        turned_ext = Rotation.from_rotvec(total).apply(k0[-1])
    np.testing.assert_allclose(k_ext, turned_ext, rtol=0, atol=1e-14)
    assert step == np.abs(P - last).max()
    near_last = P + rng.normal(0, 1e-3, P.shape)
    near_last[0] = 0.0  # P_0 = 0 in every iterate
    step = iterate(k0, k0[-1].copy(), ell, omega, near_last, no_turns(n)).step
    assert step == np.abs(P - near_last).max()  # a round's small step
    turn = omega * ell[:, None]
    Omega = np.cumsum(turn, axis=0) - turn / 2
    C_def, D_def = linearise(k, ell, np.ascontiguousarray(Omega[:, 0] if dim == 2 else Omega))
    np.testing.assert_array_equal(C, C_def)
    np.testing.assert_array_equal(D, D_def)
    if dim == 2:  # C_j n = P_j x n, D_l n = M_l x n: the rows of the plane are the iterate's nodes and middles
        np.testing.assert_array_equal(C[:, 0], P)
        np.testing.assert_allclose(D[:, 0], (P[1:] + P[:-1]) / 2, rtol=0, atol=1e-15)


@pytest.mark.parametrize("dim", [2, 3])
def test_an_iterate_from_a_reference_is_the_iterate_from_p_t_k_minus(dim):
    """The cosines and sines of an iterate by angle addition from a reference iterate (the turns of
    the last round) are those of its angles, and the iterate is the one made from P(t_k-), to
    rounding: for a round's small change (Taylor) and for a change beyond SMALL_TURN (the library)."""
    rng = np.random.default_rng(dim)
    n = 2 * BLOCK + 3
    k0 = rng.normal(size=(n, dim))
    k0 /= np.linalg.norm(k0, axis=1, keepdims=True)
    ell = rng.uniform(0.5, 1.0, n) * DS
    r = 1 if dim == 2 else 3
    zero = np.zeros((n + 1, dim))
    omega = rng.normal(0, 3.0, (n, r))
    ref = iterate(k0, k0[-1].copy(), ell, omega, zero, no_turns(n)).turns
    for size in (1e-3, 0.5):  # the change of the angles: below and beyond SMALL_TURN
        moved = omega + rng.normal(0, size, (n, r))
        warm = iterate(k0, k0[-1].copy(), ell, moved, zero, ref)
        cold = iterate(k0, k0[-1].copy(), ell, moved, zero, no_turns(n))
        np.testing.assert_array_equal(warm.turns[:, 0], cold.turns[:, 0])
        np.testing.assert_allclose(warm.turns[:, 1], np.cos(cold.turns[:, 0]), rtol=0, atol=4e-16)
        np.testing.assert_allclose(warm.turns[:, 2], np.sin(cold.turns[:, 0]), rtol=0, atol=4e-16)
        for name in ("k", "k_ext", "P"):
            np.testing.assert_allclose(getattr(warm, name), getattr(cold, name), rtol=0, atol=2e-15)
        for a, b in zip(rows(warm, ell, moved), rows(cold, ell, moved)):
            np.testing.assert_allclose(a, b, rtol=0, atol=2e-15)


def test_the_pairs_of_the_broad_phase_at_an_iterate_are_those_of_the_distance_field():
    field = DistanceField((Disc((0.1, 0.5), 0.2), HalfPlane((0.0, 0.9), (0.0, -1.0))))
    n = 3 * BLOCK + 5
    k0 = np.tile([0.0, 1.0], (n, 1))
    ell = np.full(n, DS)
    omega = np.full((n, 1), -0.5)
    origin = np.zeros((n + 1, 2))
    it = iterate(k0, k0[-1].copy(), ell, omega, origin, no_turns(n))
    P = it.P
    lo, hi = block_bounds(P[1:])
    s = field.shapes
    for margin in (DS, 0.1, 10.0):
        *got, _, _ = bounded_pairs(P[1:], lo, hi, margin, s.offsets, s.kinds, s.params, np.zeros(2, dtype=np.int64))
        expected = field.near(P[1:], margin)
        assert len(got[0]) > 0
        for a, b in zip(got, expected):
            np.testing.assert_array_equal(a, b)


def depth_after(stem: Stem, obstacle, omega: np.ndarray) -> float:
    """E (Ego) of the stem turned by omega by (pig), from the obstacle's own sdist."""
    return max(0.0, -float(obstacle.sdist(exact_nodes(stem.k, stem.lengths, omega[:, 0])[1:])[0].min()))


def trust_region(stem: Stem, obstacle, step: np.ndarray) -> np.ndarray:
    """``limit`` from omega = 0 (the iterate P(t_k-)) with the arguments a push-out gives it."""
    field = DistanceField((obstacle,))
    s = field.shapes
    shapes = (s.offsets, s.kinds, s.params, field.evaluations)
    depth_now = max(0.0, -float(obstacle.sdist(stem.nodes()[1:])[0].min()))
    omega = np.zeros((stem.n, 1))
    return limit(stem.k, stem.k_ext.copy(), stem.lengths, omega, step, depth_now, shapes, DS, TOL, no_turns(stem.n))


def test_a_small_step_is_taken_whole():
    stem = vertical_stem()
    step = np.full((stem.n, 1), 0.9 * TRUST_TURN)  # a tip turn of 0.9 TRUST_TURN (length 1)
    np.testing.assert_array_equal(trust_region(stem, Disc((0.5, 0.5), 0.1), step), step)


def test_a_large_step_from_outside_is_scaled_to_the_trust_turn():
    """The iterate is outside: no bisection, the step keeps its direction and turns by TRUST_TURN."""
    stem = vertical_stem()
    disc = Disc((0.1, 0.99), 0.09)  # beside the tip, 0.0105 from it: a candidate, not inside
    assert 0 < disc.sdist(stem.nodes()[1:])[0].min() < DS
    step = np.linspace(3.0, -1.0, stem.n)[:, None]  # turns to the left, away from the disc, back at the end
    assert largest_turn(step, stem.lengths) > 2 * TRUST_TURN
    damped = trust_region(stem, disc, step)
    assert largest_turn(damped, stem.lengths) == pytest.approx(TRUST_TURN, rel=1e-12)
    np.testing.assert_allclose(damped, step * (damped[0, 0] / step[0, 0]), rtol=1e-12)
    assert depth_after(stem, disc, damped) <= TOL


def test_a_large_step_out_of_the_obstacle_stops_on_its_boundary():
    """The tip is 0.02 deep in a disc on its right; the step turns it left, far out: cut to the boundary."""
    stem = vertical_stem()
    disc = Disc((0.3, 1.0), 0.32)
    assert depth_after(stem, disc, np.zeros((stem.n, 1))) == pytest.approx(0.02)
    step = np.full((stem.n, 1), 1.0)
    scaled = step * TRUST_TURN / largest_turn(step, stem.lengths)
    assert depth_after(stem, disc, scaled) == 0.0, "the scaled step alone carries the stem out"
    damped = trust_region(stem, disc, step)
    fraction = damped[0, 0] / scaled[0, 0]
    assert 0.05 < fraction < 0.95
    np.testing.assert_allclose(damped, fraction * scaled, rtol=1e-12)
    assert depth_after(stem, disc, damped) <= TOL, "outside up to tol"
    assert depth_after(stem, disc, (1 - 1e-6) * damped) > TOL, "the least such fraction: a little less is inside"


def test_a_large_step_that_stays_inside_is_scaled_only():
    """The scaled step does not carry the stem out: no bisection (it would end where it starts)."""
    stem = vertical_stem()
    disc = Disc((0.3, 1.0), 0.5)  # 0.2 deep: a turn of TRUST_TURN moves the tip 0.125
    step = np.full((stem.n, 1), 1.0)
    damped = trust_region(stem, disc, step)
    assert largest_turn(damped, stem.lengths) == pytest.approx(TRUST_TURN, rel=1e-12)
    assert depth_after(stem, disc, damped) > TOL


def test_the_first_iterate_is_the_last_omega_times_the_decay_with_zeros_on_the_new_segments():
    last = np.linspace(-1.0, 2.0, 8).reshape(4, 2)
    np.testing.assert_array_equal(first_iterate(last, 0.9, 6), np.vstack([0.9 * last, np.zeros((2, 2))]))
    assert first_iterate(np.zeros((0, 1)), 0.9, 6).shape == (0, 1), "no last omega_k: a cold start"


def test_the_first_iterate_is_taken_only_while_the_last_active_pairs_are_candidates():
    ell, start = np.full(6, DS), np.full((6, 1), 0.1)
    key = np.array([3, 5, 9, 12])  # the sorted keys of the candidates at P(t_k-)
    assert warm_start(start, ell, key, np.array([5, 12]))
    assert not warm_start(start, ell, key, np.array([5, 7])), "a pair active before is no candidate now"
    assert not warm_start(start, ell, key, np.zeros(0, dtype=np.int64)), "nothing was active"
    assert not warm_start(np.zeros((0, 1)), ell, key, np.array([5])), "no last omega_k"


@pytest.mark.parametrize("dim", [2, 3])
def test_a_first_iterate_beyond_the_trust_region_is_scaled_into_it_as_a_step(dim):
    ell = np.full(40, DS)
    start = np.outer(np.linspace(2.0, -0.5, 40), [1.0] if dim == 2 else [0.3, -1.0, 0.5])
    assert largest_turn(start, ell) > TRUST_TURN
    scaled, was = within_trust_region(start, ell)
    assert was and largest_turn(scaled, ell) == pytest.approx(TRUST_TURN, rel=1e-12)
    np.testing.assert_allclose(scaled, start * (TRUST_TURN / largest_turn(start, ell)), rtol=1e-15)
    inside = start * (0.9 * TRUST_TURN / largest_turn(start, ell))
    same, was = within_trust_region(inside, ell)
    assert not was
    np.testing.assert_array_equal(same, inside)


def test_a_wound_soft_vine_starts_every_push_out_from_the_last_one(monkeypatch):
    """Simulation 2 with a soft vine (beta 0.5, gamma 10) winds round the small disc; at ds 0.02 the last
    omega_k turns the stem there by more than TRUST_TURN.  Each such push-out starts from it, scaled, and
    meets the KKT conditions (a cold start from omega = 0 took 5.3 rounds there, the scaled start 3.8)."""
    seen, keep = [], sqp.PushOut.keep

    def watched(push_out, stem, call, done):
        ell, last, factor = call[2], call[9], call[10]  # the arguments of the push-out's rounds
        breakdown = keep(push_out, stem, call, done)
        if done.rounds and len(last):  # whether it started warm: the same rounds made again from the arguments
            seen.append((largest_turn(first_iterate(last, factor, len(ell)), ell), push_out.again().warm, done.status))
        return breakdown

    monkeypatch.setattr(sqp.PushOut, "keep", watched)
    monkeypatch.setattr(solver, "STEPS_PER_CALL", 1)  # a compiled call a step: every push-out is kept
    scene, model = simulation2(10.0)
    run = simulate(scene, dataclasses.replace(model, beta=0.5), SolverOptions(ds=0.02, T=9.0, scheme="midpoint"))
    assert run.summary.status == "completed"
    beyond = [(warm, status) for turn, warm, status in seen if turn > TRUST_TURN]
    assert len(beyond) > len(seen) / 2
    assert all(warm and status == SOLVED for warm, status in beyond)


def test_the_first_iterate_of_a_push_out_is_the_last_omega_scaled_into_the_trust_region(monkeypatch):
    """The rounds' first iterate (their omega after no round, ``pushout_max_iter`` 0) is e^{-beta dt} times the last
    omega_k where that turns no tangent by more than TRUST_TURN, and that scaled by TRUST_TURN / its largest turn
    where it does, to the last bit (the wound soft vine of the test above has both)."""
    calls, keep = [], sqp.PushOut.keep

    def watched(push_out, stem, call, done):
        calls.append(call)
        return keep(push_out, stem, call, done)

    monkeypatch.setattr(sqp.PushOut, "keep", watched)
    monkeypatch.setattr(solver, "STEPS_PER_CALL", 1)
    scene, model = simulation2(10.0)
    simulate(scene, dataclasses.replace(model, beta=0.5), SolverOptions(ds=0.02, T=6.0, scheme="midpoint"))
    seen = {False: 0, True: 0}
    for call in calls:
        ell, warm, last, factor = call[2], call[8], call[9], call[10]
        start = first_iterate(last, factor, len(ell))
        tol, margin, _, rate = call[7]
        done = sqp.rounds(*call[:7], (tol, margin, 0, rate), *call[8:])
        if not done.warm:
            continue
        turn = largest_turn(start, ell)
        beyond = turn > TRUST_TURN
        expected = start * (TRUST_TURN / turn) if beyond else start
        np.testing.assert_array_equal(done.omega, expected)
        seen[beyond] += 1
    assert seen[False] > 10 and seen[True] > 10


def test_a_push_out_stopped_before_the_kkt_conditions_is_a_breakdown_at_its_deepest_node():
    """pushout_max_iter = 1 on a disc entered by ds / 2 at the tip, on a short last segment: one round leaves
    O(E^2) (ol3), more than tol.  The push-out's Phi is inf at the nodes that are no candidates (farther than
    the margin plus the travel since P(t_k-), sqrt(2) times the largest move of a coordinate in one round), finite
    at every node within the margin of P(t_k-) (one of them has left it) and the obstacle's sdist at those within
    the margin."""
    stem = Stem(np.tile([0.0, 1.0], (50, 1)), np.append(np.full(49, DS), 0.5 * DS), DS)
    disc = Disc((0.3, stem.nodes()[-1, 1]), 0.3 + 0.5 * DS)
    options = SolverOptions(ds=DS, pushout_max_iter=1, pushout_tol=1e-5)
    start = copy.deepcopy(stem)
    out = PushOut(DistanceField((disc,)), Model(beta=0.5, kappa=1.0), options)(stem)
    assert out.iterations == 1 and out.E_before == pytest.approx(0.5 * DS)
    P = exact_nodes(start.k, start.lengths, out.omega)  # the last iterate P(omega_k) by (pig)
    np.testing.assert_allclose(stem.nodes(), P, atol=1e-13)
    phi = disc.sdist(P[1:])[0]
    deepest = int(np.argmin(phi)) + 1
    assert deepest == stem.n, "the tip is the deepest node"
    reach = DS + np.sqrt(2) * np.abs(P - start.nodes()).max()
    assert np.all(np.isinf(out.phi[phi >= reach])) and np.count_nonzero(phi >= reach) > 10
    before = disc.sdist(start.nodes()[1:])[0]  # within the margin of P(t_k-): still a candidate, where it went
    assert np.all(np.isfinite(out.phi[before < DS])) and np.count_nonzero((before < DS) & (phi >= DS)) > 0
    np.testing.assert_allclose(out.phi[phi < DS], phi[phi < DS], rtol=0, atol=1e-12)
    assert options.pushout_tol * DS ** 2 < -phi.min() < 0.1 * out.E_before, "one round: less deep, not out"
    where = out.breakdown
    assert where is not None and where.node == deepest
    assert where.s == pytest.approx(np.linalg.norm(np.diff(P, axis=0), axis=1)[:deepest].sum(), rel=1e-12)
    np.testing.assert_allclose(where.point, P[deepest], atol=1e-13)
    assert where.depth == pytest.approx(-phi.min(), rel=1e-9)
    assert np.isnan(where.row_norm)
    text = re.fullmatch(r"push-out did not reach the KKT conditions to (\S+) in 1 rounds \(infeasibility (\S+), "
                        r"complementarity (\S+), step (\S+)\)", where.message)
    assert text, where.message
    assert float(text.group(1)) == pytest.approx(options.pushout_tol * DS ** 2, rel=1e-3)
    assert float(text.group(2)) == pytest.approx(-phi.min(), rel=1e-2)
    # the deepest node, the tip, carries mass: complementarity is at least its depth
    assert float(text.group(3)) >= 0.99 * -phi.min()
    # the step: the largest move of a node from P(t_k-), the rows' first round
    assert float(text.group(4)) == pytest.approx(np.abs(P - start.nodes()).max(), rel=1e-2)


def test_kkt_residuals_are_depth_largest_gap_of_the_active_pairs_and_the_step():
    """``kkt``: E of Phi, the largest |Phi_c| over the pairs with mu_c > 0 (inf when one of them is no
    longer a candidate) and the step as given."""
    phi, key = np.array([-0.3, 0.2, -0.1, 0.05]), np.array([11, 12, 21, 30])
    assert kkt(phi, key, np.array([12, 30]), 0.5) == (0.3, 0.2, 0.5)
    assert kkt(phi, key, np.array([21]), 0.0) == (0.3, 0.1, 0.0)
    assert kkt(phi, key, np.array([12, 40]), 0.0)[1] == np.inf  # pair 40 left the margin
    assert kkt(phi, key, np.zeros(0, dtype=np.int64), 0.0)[1] == 0.0


def test_the_push_out_evaluates_no_distance_of_a_far_obstacle():
    """The candidate queries of every round go through the broad phase: a disc far from the stem
    costs no distance evaluation, the near one fewer than one per node and query."""
    stem = vertical_stem()
    near, far = Disc((0.045, 0.8), 0.05), Disc((5.0, 5.0), 0.5)
    field = DistanceField((near, far))
    out = PushOut(field, Model(), SolverOptions(ds=DS))(stem)
    assert out.iterations >= 1 and out.breakdown is None and out.E_before > 0
    assert field.evaluations[1] == 0
    assert 0 < field.evaluations[0] < (out.iterations + 1) * stem.n


def test_a_push_out_with_nothing_inside_hands_out_no_program():
    """Nothing penetrates (a candidate within the margin only): no round, omega = 0, mu = 0, no working set."""
    stem = vertical_stem()
    wall = HalfPlane((0.5 * DS, 0.0), (-1.0, 0.0))  # x < DS / 2 is outside: every node is a candidate
    push_out = PushOut(DistanceField((wall,)), Model(), SolverOptions(ds=DS))
    out = push_out(stem)
    assert out.iterations == 0 and out.breakdown is None
    assert not np.any(out.omega) and not np.any(out.mu)
    assert push_out.program.work.size == 0 and not np.any(push_out.program.mu)


@pytest.mark.parametrize("ds", [0.02, 0.01])
def test_the_push_out_leaves_no_node_deeper_than_pushout_tol_ds_squared(ds):
    """(Ego): the tolerance is pushout_tol * ds^2.  With pushout_tol = 1 a stem entering a disc by ds / 2
    is pushed out to within ds^2 of it; one entering by ds^2 / 2 is left alone (no round, omega = 0)."""
    n = round(1 / ds)
    options = SolverOptions(ds=ds, pushout_tol=1.0)
    for depth, pushed in ((ds / 2, True), (ds ** 2 / 2, False)):
        stem = Stem(np.tile([0.0, 1.0], (n, 1)), np.full(n, ds), ds)
        disc = Disc((0.3, 0.9), 0.3 + depth)
        out = PushOut(DistanceField((disc,)), Model(beta=0.5, kappa=1.0), options)(stem)
        assert out.breakdown is None and out.E_before == pytest.approx(depth)
        after = -float(disc.sdist(stem.nodes()[1:])[0].min())
        assert after <= ds ** 2
        assert (out.iterations > 0) == pushed and bool(np.any(out.omega)) == pushed
        if not pushed:
            assert after == pytest.approx(depth), "left where it was"


def test_beside_a_wall_from_the_root_the_push_out_reports_phi_at_every_node_near_an_obstacle():
    """A stem rooted ds / 2 from a wall that runs along it, its upper part pushed off a disc on the same
    side: every node ends outside both, mu_k lives on the disc's boundary (complementarity), and the
    push-out's Phi at the nodes 1..n is the nearest obstacle's own sdist wherever that is within the
    margin (inf only off the candidates)."""
    stem = vertical_stem()
    wall = HalfPlane((0.5 * DS, 0.0), (-1.0, 0.0))  # x < DS / 2 outside: the root and every node within DS
    disc = Disc((0.3, 0.9), 0.3 + 0.5 * DS)
    options = SolverOptions(ds=DS)
    out = PushOut(DistanceField((wall, disc)), Model(beta=0.5, kappa=1.0), options)(stem)
    assert out.breakdown is None and out.iterations > 1 and out.E_before == pytest.approx(0.5 * DS)
    nodes = stem.nodes()
    phi_wall, phi_disc = wall.sdist(nodes[1:])[0], disc.sdist(nodes[1:])[0]
    assert min(phi_wall.min(), phi_disc.min()) >= -TOL
    assert out.mu.shape == (stem.n + 1,) and out.mu.sum() > 0
    assert np.abs(phi_disc[out.mu[1:] > 0]).max() <= TOL
    nearest = np.minimum(phi_wall, phi_disc)
    assert np.all(nearest < DS), "every node is a candidate"
    np.testing.assert_allclose(out.phi, nearest, rtol=0, atol=1e-12)


def test_a_push_out_out_of_proportion_is_a_breakdown_at_the_tip():
    """breakdown_rate = 0.1: the tip, on a short last segment, 0.01 deep in a disc beside it, needs more than
    0.1 rad per unit depth.  The breakdown names the tip (the deepest node of the working set), its arc
    length t, its point, its depth and the norm of its row in the energy's metric, |a|_{D^-1} with the
    dense row of (disp) (``tests/stemsolver/pushout/linearised.py``), all at P(t_k-): no rotation is applied."""
    stem = Stem(np.tile([0.0, 1.0], (50, 1)), np.append(np.full(49, DS), 0.5 * DS), DS)
    tip = stem.nodes()[-1]
    disc = Disc((0.3, tip[1]), 0.3 + 0.01)
    model = Model(beta=0.5, kappa=1.0)
    start = copy.deepcopy(stem)
    out = PushOut(DistanceField((disc,)), model, SolverOptions(ds=DS, breakdown_rate=0.1))(stem)
    where = out.breakdown
    assert where is not None and out.iterations == 1
    np.testing.assert_array_equal(stem.nodes(), start.nodes())
    assert where.node == stem.n and where.s == pytest.approx(49.5 * DS, rel=1e-12)
    np.testing.assert_allclose(where.point, tip, atol=1e-15)
    assert where.depth == pytest.approx(0.01, rel=1e-9)
    row = dense_rows(start, start.nodes(), np.array([stem.n]), np.array([[-1.0, 0.0]]))[0]  # n at the tip: -e_x
    assert where.row_norm == pytest.approx(np.sqrt(row @ inverse_energy_weights(start, model, row)), rel=1e-9)
    text = re.fullmatch(r"the push-out needs a rotation of (\S+) rad to remove a depth E = 0\.01, (\S+) rad per "
                        r"unit depth, beyond breakdown_rate = 0\.1: no small push-out \(B\); deepest node "
                        r"s = 0\.99 at depth 0\.01, row norm (\S+)", where.message)
    assert text, where.message
    turn = float(text.group(1))
    assert turn > 0.1 * 0.01 and float(text.group(2)) == pytest.approx(turn / 0.01, rel=1e-2)
    assert float(text.group(3)) == pytest.approx(where.row_norm, rel=1e-2)
    assert turn == pytest.approx(least_turn(start, model, row[None], np.array([0.01])), rel=5e-3)  # 3 digits


def test_a_push_out_made_again_is_the_same_push_out_and_counts_no_distance():
    """A push-out keeps the outcome of its rounds; ``again()`` makes the same rounds from the arguments it
    kept, with their last program and diagnosis: the same omega_k, mu_k, Phi, E and J to the last bit at
    every contact step of Simulation 2, and the run's count of distance evaluations is left as it was."""
    sim = Simulation(*simulation2(7.0), SolverOptions(ds=0.02, T=9.0, scheme="rotation"))
    sim.steps_per_call = 1  # a compiled call a step: the push-out kept is each record's
    assert sim.push_out.again() is None and sim.push_out.program is None, "no push-out yet"
    contact_steps = 0
    for record in sim.steps():
        if not record.pushout_iterations:
            continue
        contact_steps += 1
        counted = sim.work.distance_evaluations.copy()
        done = sim.push_out.again()
        np.testing.assert_array_equal(sim.work.distance_evaluations, counted)
        np.testing.assert_array_equal(done.omega[:, 0], record.omega)
        np.testing.assert_array_equal(done.mass[record.chi], record.mu)
        assert (done.rounds, done.E_after, done.energy, done.status) == (record.pushout_iterations, record.E_after,
                                                                         record.energy, SOLVED)
        np.testing.assert_array_equal(done.k, sim.stem.k)
        program = sim.push_out.program  # mu_k of the last program: on its working set, >= 0 there
        assert len(program.work) and np.all(program.mu[program.work] >= 0)
        assert not np.any(np.delete(program.mu, program.work))
    assert sim.summary.status == "completed" and contact_steps > 100
