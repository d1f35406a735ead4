"""The push-out in space (mino)-(const3), (pig): omega in R^3, the twist/bend energy
(E33)/(E35), its minimiser (nec3), (RC_mod), and the paper's penetration estimate.

The configurations are curved 3D stems with finite alpha (PP) crossing an
inclined capsule (a branch) and a ball.  The constraint matrix and the QP are
rebuilt here independently, by loops over (disp): the displacement of P_j along
n_j is sum_{l<j} ell_l omega_l . ((P_j - M_l) x n_j).
"""
from __future__ import annotations

import copy
from dataclasses import replace

import numpy as np
import pytest
from scipy.optimize import minimize

from stemsolver import Capsule, CurveStem, Disc, Model, Scene, SolverOptions, StraightStem, simulate
from stemsolver.shapes.field import DistanceField
from stemsolver.pushout.sqp import NOT_REACHED, PushOut, PushOutStep, penetration, rounds
from stemsolver.problem.stem import Stem

from tests.stemsolver.pushout.pushout_oracle import slsqp_exact

DS = 0.02


def helix(u):
    """A helix of radius 0.3 about the vertical through (0, 0.3), rising 0.6 per radian, from the root."""
    return np.stack((0.3 * np.sin(u), 0.3 * (1 - np.cos(u)), 0.6 * u), axis=1)


def grazing(shape, stem: Stem, depth: float):
    """``shape`` resized so that the stem's nodes cross its boundary by ``depth``.

    ``shape`` is a capsule or ball of radius 0 (its axis or centre); the stem
    stays outside its core, so the penetration is the grazing of a side.
    """
    core = shape.sdist(stem.nodes()[1:])[0].min() + shape.radius
    return replace(shape, radius=core + depth)


def helix_stem(alpha: float = 3.0) -> Stem:
    k, h = CurveStem(helix, 0.0, 2.5).discretize(DS)
    stem = Stem(k, h, DS, alpha)
    stem.t += 0.4  # cells born before the grid's first: every age t - sigma > 0.4
    return stem


def contact_problem(c1: float, c2: float, depth: float = 0.6 * DS):
    """Stem, obstacles (an inclined branch and a ball, both grazed) and model of a push-out."""
    stem = helix_stem()
    branch = grazing(Capsule((-1.0, 0.7, 0.2), (1.2, -0.4, 1.9), 0.0), stem, depth)
    ball = grazing(Disc((0.55, 0.35, 1.3), 0.0), stem, depth)
    model = Model(beta=1.5, kappa=1.0, alpha=stem.alpha, c1=c1, c2=c2)
    return stem, (branch, ball), model


def one_round(stem, obstacles, model):
    """One linearise-solve-rotate round of the push-out on a copy of ``stem``: the push-out's rounds
    (:func:`~stemsolver.pushout.rounds`, from its own arguments) allowed one round, with tol 0 so that
    the round runs whatever the depth and the rounds stop after it."""
    moved = copy.deepcopy(stem)
    *args, (_, margin, _, rate), warm, last, factor = PushOut(DistanceField(obstacles), model,
                                                              SolverOptions(ds=DS)).arguments(moved)
    done = rounds(*args, (0.0, margin, 1, rate), warm, last, factor)
    assert done.rounds == 1 and done.status == NOT_REACHED and not done.warm
    moved.k, moved.k_ext = done.k, done.k_ext
    return moved, PushOutStep(done.omega, done.mass, done.phi, done.rounds, done.E_before, done.E_after, done.energy)


def dense_constraints(stem: Stem, obstacles, margin: float, mu: np.ndarray):
    """A (m, n, 3) and h (m,) of the linearised constraints A omega >= h, by loops over (disp),
    at the nodes within ``margin`` of an obstacle or carrying mass of ``mu`` (nodes 0..n)."""
    nodes = stem.nodes()
    field = DistanceField(obstacles)
    phi, normal, _ = field.sdist(nodes[1:])
    cand = np.flatnonzero((phi < margin) | (mu[1:] > 0))
    mid = stem.midpoints()
    A = np.zeros((cand.size, stem.n, 3))
    for row, c in enumerate(cand):
        j = c + 1
        for l in range(j):
            A[row, l] = stem.lengths[l] * np.cross(nodes[j] - mid[l], normal[c])
    return A, -phi[cand], cand


def twist_bend(stem: Stem, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The components of v along k (twist) and orthogonal to k (bend), per segment."""
    twist = np.sum(v * stem.k, axis=1, keepdims=True) * stem.k
    return twist, v - twist


def energy_e35(stem: Stem, model: Model, omega: np.ndarray) -> float:
    """(E35) on the segments: 1/2 sum ell e^{beta (t - sigma)} (c1 |tw|^2 + c2 |bd|^2)."""
    twist, bend = twist_bend(stem, omega)
    density = model.c1 * np.sum(twist ** 2, axis=1) + model.c2 * np.sum(bend ** 2, axis=1)
    return 0.5 * float(np.sum(stem.lengths * np.exp(model.beta * stem.age) * density))


WEIGHTS = [(1.0, 1.0), (0.2, 1.0), (5.0, 0.5)]


@pytest.mark.parametrize("c1, c2", WEIGHTS)
def test_omega_is_nec3_of_mu_and_satisfies_the_kkt_conditions(c1, c2):
    stem, obstacles, model = contact_problem(c1, c2)
    _, out = one_round(stem, obstacles, model)
    A, h, cand = dense_constraints(stem, obstacles, DS, out.mu)
    mu = out.mu[cand + 1]
    assert np.all(out.mu >= 0) and mu.sum() > 0
    phi = DistanceField(obstacles).sdist(stem.nodes()[1:])[0]
    assert phi[out.mu[1:] > 0].max() < DS  # mu_k lives on the (linearised) contact set (423)
    # (nec3): omega^twist = e^{-beta(t-s)}/c1 (sum_j mu_j (P_j - M_l) x n_j)^twist, same for bend with c2
    lever = np.einsum("j,jlc->lc", mu, A) / stem.lengths[:, None]
    decay = np.exp(-model.beta * stem.age)[:, None]
    twist, bend = twist_bend(stem, lever)
    omega_twist, omega_bend = twist_bend(stem, out.omega)
    scale = np.abs(out.omega).max()
    assert np.abs(omega_twist).max() >= 1e-3 * scale  # the twist part is not trivially zero
    np.testing.assert_allclose(omega_twist, decay * twist / c1, atol=1e-10 * scale)
    np.testing.assert_allclose(omega_bend, decay * bend / c2, atol=1e-10 * scale)
    # primal feasibility and complementary slackness of the linearised constraints
    slack = np.einsum("jlc,lc->j", A, out.omega) - h
    assert slack.min() >= -1e-9 * np.abs(h).max()
    np.testing.assert_allclose(mu * slack, 0.0, atol=1e-10 * mu.max() * np.abs(h).max())
    assert np.any(h > 0), "the configuration must penetrate"


@pytest.mark.parametrize("c1, c2", WEIGHTS)
def test_omega_minimises_the_twist_bend_energy_e35(c1, c2):
    """The QP solved independently in the primal variables omega (SLSQP) has the same minimiser."""
    stem, obstacles, model = contact_problem(c1, c2)
    _, out = one_round(stem, obstacles, model)
    A, h, _ = dense_constraints(stem, obstacles, DS, out.mu)
    weight = stem.lengths * np.exp(model.beta * stem.age)
    kk = np.einsum("lp,lq->lpq", stem.k, stem.k)
    metric = weight[:, None, None] * ((c1 - c2) * kk + c2 * np.eye(3))
    lam, vec = np.linalg.eigh(metric)  # whiten per segment: x_l = metric_l^{1/2} omega_l
    root_inv = np.einsum("lpr,lr,lqr->lpq", vec, lam ** -0.5, vec)
    rows = np.einsum("jlp,lpq->jlq", A, root_inv).reshape(len(h), -1)
    result = minimize(lambda x: 0.5 * x @ x, np.zeros(rows.shape[1]), jac=lambda x: x,
                      constraints=[{"type": "ineq", "fun": lambda x: rows @ x - h, "jac": lambda x: rows}],
                      method="SLSQP", options={"ftol": 1e-15, "maxiter": 200})
    assert result.success, result.message
    omega = np.einsum("lpq,lq->lp", root_inv, result.x.reshape(-1, 3))
    np.testing.assert_allclose(out.omega, omega, atol=1e-6 * np.abs(omega).max())
    assert out.energy == pytest.approx(energy_e35(stem, model, out.omega), rel=1e-12)
    assert out.energy == pytest.approx(0.5 * result.x @ result.x, rel=1e-6)


def test_equal_weights_give_the_energy_e3_and_the_isotropic_minimiser_410():
    """c1 = c2 = c: (E33) is c times (E3), and omega = e^{-beta(t-s)}/c sum mu (P_j - M_l) x n_j (410)."""
    c = 2.5
    stem, obstacles, model = contact_problem(c, c)
    _, out = one_round(stem, obstacles, model)
    A, _, cand = dense_constraints(stem, obstacles, DS, out.mu)
    lever = np.einsum("j,jlc->lc", out.mu[cand + 1], A) / stem.lengths[:, None]
    np.testing.assert_allclose(out.omega, np.exp(-model.beta * stem.age)[:, None] * lever / c,
                               atol=1e-10 * np.abs(out.omega).max())
    e3 = 0.5 * np.sum(stem.lengths * np.exp(model.beta * stem.age) * np.sum(out.omega ** 2, axis=1))
    assert out.energy == pytest.approx(c * e3, rel=1e-12)


def test_stiff_twist_suppresses_the_twist_component_of_omega():
    """c1 -> inf: |omega^twist| = O(1/c1), and the bend part converges."""
    twist, bend = [], []
    for c1 in (1e1, 1e3, 1e5):
        stem, obstacles, model = contact_problem(c1, 1.0)
        _, out = one_round(stem, obstacles, model)
        tw, bd = twist_bend(stem, out.omega)
        twist.append(np.abs(tw).max())
        bend.append(bd)
    assert twist[1] <= 2e-2 * twist[0] and twist[2] <= 2e-2 * twist[1]
    assert twist[2] <= 1e-4 * np.abs(bend[2]).max()
    np.testing.assert_allclose(bend[2], bend[1], atol=1e-2 * np.abs(bend[2]).max())


def test_push_out_removes_the_penetration_and_each_round_squares_it():
    """E after the push-out is below pushout_tol ds^2; one round from depth E leaves O(E^2) (pen1), (ol3)."""
    after_one_round = []
    depths = (0.8 * DS, 0.4 * DS, 0.2 * DS)
    for depth in depths:
        stem, obstacles, model = contact_problem(0.5, 1.0, depth)
        moved, out = one_round(stem, obstacles, model)
        after_one_round.append(penetration(DistanceField(obstacles).sdist(moved.nodes()[1:])[0]))
        assert out.E_before == pytest.approx(depth, rel=1e-6)
        options = SolverOptions(ds=DS)
        full = PushOut(DistanceField(obstacles), model, options)(copy.deepcopy(stem))
        assert full.breakdown is None
        assert full.E_after <= options.pushout_tol * DS ** 2
    ratios = np.array(after_one_round) / np.array(depths) ** 2
    assert after_one_round[0] < 0.1 * depths[0]
    assert ratios.max() <= 4 * ratios.min(), ratios


@pytest.mark.parametrize("direction", [(0.0, 0.0, 1.0), (0.3, 0.4, 0.866), (-0.5, 0.7, 0.5)])
def test_a_straight_stem_meeting_a_ball_head_on_is_a_breakdown(direction):
    """(B) in space: the tip meets the boundary perpendicularly with a straight free part."""
    k = np.asarray(direction) / np.linalg.norm(direction)
    ball = Disc(tuple(1.5 * k), 0.4)
    run = simulate(Scene(StraightStem(0.5, tuple(k)), (ball,)), Model(beta=1.0, kappa=0.0), SolverOptions(ds=DS, T=2.0))
    assert run.summary.status == "breakdown"
    assert run.summary.breakdown["s"] == pytest.approx(1.5 - ball.radius, abs=2 * DS)
    assert all(np.isfinite(r.P).all() for r in run.records)


def test_push_out_is_the_exact_minimiser_in_space():
    """A curved 3D stem with finite alpha grazing an inclined branch and a ball, c1 != c2."""
    stem, obstacles, model = contact_problem(0.3, 1.2, depth=0.02)
    moved = copy.deepcopy(stem)
    out = PushOut(DistanceField(obstacles), model, SolverOptions(ds=0.02))(moved)
    assert out.breakdown is None and out.E_before > 0
    omega, energy = slsqp_exact(stem, obstacles, model)
    np.testing.assert_allclose(out.omega, omega, rtol=0, atol=1e-6 * np.abs(omega).max())
    assert out.energy == pytest.approx(energy, rel=1e-6)
