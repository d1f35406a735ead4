"""The clinging law of Section 7: eta(d) = gamma (1 - e^{-d}) below delta0, constant above,
and its derivative, the strength of grad psi in (PSD)/(PSD2), against the paper's formula."""
from __future__ import annotations

import numpy as np
import pytest

from stemsolver import Clinging, Disc, Model, StraightStem
from stemsolver.shapes.field import DistanceField
from stemsolver.regular.forces import GrowthField
from stemsolver.problem.stem import Stem

LAWS = [Clinging(7.0, 0.05), Clinging(0.5, 0.2), Clinging(12.0, 1.5)]


def paper_eta(gamma: float, delta0: float, d: float) -> float:
    """eta(d) of Section 7, one value at a time."""
    return gamma * (1.0 - np.exp(-d)) if d < delta0 else gamma * (1.0 - np.exp(-delta0))


@pytest.mark.parametrize("law", LAWS, ids=str)
def test_eta_is_the_paper_s_formula(law):
    d = np.concatenate((np.linspace(0.0, 3 * law.delta0, 61), [law.delta0, 10.0]))
    expected = [paper_eta(law.gamma, law.delta0, x) for x in d]
    np.testing.assert_allclose(law.eta(d), expected, rtol=1e-14, atol=0.0)


@pytest.mark.parametrize("law", LAWS, ids=str)
def test_eta_prime_is_gamma_e_minus_d_below_delta0_and_zero_above(law):
    below = np.linspace(0.0, law.delta0, 40, endpoint=False)
    np.testing.assert_allclose(law.eta_prime(below), law.gamma * np.exp(-below), rtol=1e-14)
    assert np.all(law.eta_prime(np.array([law.delta0, 1.01 * law.delta0, 10.0])) == 0.0)
    # the derivative of the paper's eta by central differences, inside each piece
    step = 1e-6 * law.delta0
    inner = below[1:]
    slope = [(paper_eta(law.gamma, law.delta0, x + step) - paper_eta(law.gamma, law.delta0, x - step)) / (2 * step)
             for x in inner]
    np.testing.assert_allclose(law.eta_prime(inner), slope, rtol=1e-7)


def test_the_clinging_bracket_is_gamma_e_minus_d_times_n_cross_k():
    """Psi of a vine without gravity, one segment within delta0 of a disc: the planar bracket
    grad psi x k = gamma e^{-d} (n x k) with d the midpoint's distance, the weight e^{-beta age} ell."""
    k, h = StraightStem(1.0, (1.0, 0.0)).discretize(0.1)
    stem = Stem(k, h, 0.1)
    mid = stem.midpoints()
    d0 = 0.03  # the midpoint of segment 4 is d0 under a disc of radius 0.5
    disc = Disc((mid[4, 0], mid[4, 1] - d0 - 0.5), 0.5)
    law = Clinging(gamma=7.0, delta0=0.05)
    model = Model(beta=1.5, kappa=0.0, clinging=law)
    psi = GrowthField(model, frozenset({"clinging"}), DistanceField((disc,)), 2).weighted(stem)
    expected = np.zeros(stem.n)
    normal = (mid - disc.center) / np.linalg.norm(mid - disc.center, axis=1)[:, None]
    d = np.linalg.norm(mid - disc.center, axis=1) - disc.radius
    near = d < law.delta0
    assert near.sum() >= 1 and np.isclose(d[4], d0)
    cross = normal[:, 0] * stem.k[:, 1] - normal[:, 1] * stem.k[:, 0]
    age = stem.t - (np.arange(stem.n) * stem.ds + stem.h / 2)
    expected[near] = (law.gamma * np.exp(-d) * cross * np.exp(-model.beta * age) * stem.h)[near]
    np.testing.assert_allclose(psi, expected, rtol=1e-12, atol=1e-15)
