"""The regular step in space: exact rotations R[omega] (R) by Rodrigues' formula,
Psi of (PSD2) with gravity kappa (k x e3), clinging grad psi(P) x k, the stiffness
factor and finite alpha (PP), and the symmetry of the whole scheme under rotations
about the vertical e3."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.spatial.transform import Rotation

from stemsolver import (Capsule, Clinging, CurveStem, Disc, HalfPlane, Model, Scene, SolverOptions, StraightStem,
                        simulate)
from stemsolver.shapes.field import DistanceField
from stemsolver.regular.forces import GrowthField
from stemsolver.geometry.vectors import rotate
from stemsolver.problem.model import SCHEMES
from stemsolver.problem.stem import Stem


def test_rodrigues_is_the_rotation_of_the_rotation_vector():
    rng = np.random.default_rng(6)
    w = np.concatenate((rng.normal(size=(50, 3)) * 2.0, rng.normal(size=(5, 3)) * 1e-9, np.zeros((1, 3))))
    v = rng.normal(size=(len(w), 3))
    np.testing.assert_allclose(rotate(v, w), Rotation.from_rotvec(w).apply(v), atol=1e-14 * np.abs(v).max() * 10)
    np.testing.assert_allclose(np.linalg.norm(rotate(v, w), axis=1), np.linalg.norm(v, axis=1), rtol=1e-14)


def curved_stem(alpha: float) -> Stem:
    k, h = CurveStem(lambda u: np.stack((0.2 * np.sin(2 * u), 0.3 * u ** 2, u), axis=1), 0.0, 1.2).discretize(0.01)
    stem = Stem(k, h, 0.01, alpha)
    stem.t += 0.3
    return stem


def test_psi_is_psd2_with_gravity_clinging_stiffness_and_elongation():
    """Psi ell per segment against (PSD2) rebuilt from the distance alone: grad psi by central differences."""
    stem = curved_stem(alpha=2.0)
    mid = stem.midpoints()
    clinging = Clinging(gamma=5.0, delta0=0.05)
    # a branch and a ball whose boundaries pass within delta0 of some midpoints
    branch = Capsule((-1.0, 0.1, 0.3), (1.0, 0.1, 0.9), 0.0)
    branch = Capsule(branch.a, branch.b, float(np.quantile(branch.sdist(mid)[0], 0.02)) - 0.03)
    ball = Disc(tuple(mid[90] + [0.3, 0.0, 0.0]), 0.27)
    model = Model(beta=1.3, kappa=0.8, clinging=clinging, alpha=stem.alpha)
    field = DistanceField((branch, ball))
    psi = GrowthField(model, frozenset({"gravity", "clinging"}), field, 3).weighted(stem)

    def potential(x):  # psi = eta(d) with the eta of Section 7, written out
        d = np.maximum(field.sdist(x)[0], 0.0)
        return clinging.gamma * (1.0 - np.exp(-np.minimum(d, clinging.delta0)))

    step = 1e-6
    grad = np.stack([(potential(mid + step * e) - potential(mid - step * e)) / (2 * step) for e in np.eye(3)], axis=1)
    bracket = model.kappa * np.cross(stem.k, [0.0, 0.0, 1.0]) + np.cross(grad, stem.k)
    start, end = stem.start, stem.start + stem.h
    ell = np.array([quad(lambda s: 1 - np.exp(-stem.alpha * (stem.t - s)), a, b)[0] for a, b in zip(start, end)])
    np.testing.assert_allclose(stem.lengths, ell, rtol=1e-12)  # (PP)
    expected = bracket * (np.exp(-model.beta * stem.age) * ell)[:, None]
    near = field.sdist(mid)[0] < clinging.delta0
    assert 5 < near.sum() < len(mid) - 5, "some midpoints must feel the obstacles, some not"
    np.testing.assert_allclose(psi, expected, atol=1e-7 * np.abs(expected).max())
    # clinging turns k towards the obstacle: (grad psi x k) x k . n < 0 where grad psi != 0
    n = field.sdist(mid)[1]
    turn = np.cross(np.cross(grad, stem.k), stem.k)
    assert np.all(np.sum(turn[near] * n[near], axis=1) < 0)


def branch_scene(turn: Rotation) -> Scene:
    """A vine and an inclined branch over the ground, the whole scene rotated by ``turn``."""
    a, b = turn.apply([[-0.6, 0.15, 0.4], [0.9, 0.15, 3.0]])
    return Scene(StraightStem(0.1, tuple(turn.apply([0.05, 0.0, 1.0]))),
                 (Capsule(tuple(a), tuple(b), 0.3), HalfPlane((0.0, 0.0, -0.05), (0.0, 0.0, 1.0))))


@pytest.mark.parametrize("scheme", SCHEMES)
def test_tangents_stay_unit_vectors_in_space(scheme):
    run = simulate(branch_scene(Rotation.identity()), Model(beta=2, kappa=1, clinging=Clinging(12, 0.05), c1=0.3),
                   SolverOptions(ds=0.04, T=3.0, scheme=scheme))
    drift = max(r.k_drift for r in run.records)
    if scheme == "euler":
        assert drift > 1e-6  # the baseline does not keep |k| = 1: the measure can see a drift
    else:
        assert drift <= 1e-13


def test_the_scheme_commutes_with_rotations_about_the_vertical():
    """Gravity only sees e3: rotating the whole scene about e3 rotates every curve of the run.

    Up to the push-out's stopping tolerance pushout_tol ds^2: the KKT stop of the two runs
    may fall in different rounds, each leaving the iterate within that of the minimiser."""
    model, options = Model(beta=2, kappa=1, clinging=Clinging(12, 0.05), c1=0.3, c2=1.5), SolverOptions(ds=0.04, T=3.5)
    turn = Rotation.from_rotvec([0.0, 0.0, 0.9])
    base, turned = simulate(branch_scene(Rotation.identity()), model, options), simulate(branch_scene(turn), model, options)
    assert base.summary.status == turned.summary.status == "completed"
    assert max(r.pushout_iterations for r in base.records) > 0
    for r0, r1 in zip(base.records, turned.records, strict=True):
        np.testing.assert_allclose(r1.P, turn.apply(r0.P), atol=options.pushout_tol * options.ds ** 2)
        np.testing.assert_array_equal(r1.chi, r0.chi)
