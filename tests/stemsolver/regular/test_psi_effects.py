"""Psi of (PSD2) per segment with each effect of a run alone and both together, in the plane and in
space, against the bracket rebuilt from the paper: kappa (k x e3) when gravity is an effect (whatever
the model's kappa otherwise), grad psi(P) x k with psi = eta(d) of Section 7 by central differences
of the distance when clinging is, both weighted by e^{-beta (t - sigma)} ell."""
from __future__ import annotations

import numpy as np
import pytest

from stemsolver import Clinging, CurveStem, Disc, Model, Union
from stemsolver.shapes.field import DistanceField
from stemsolver.regular.forces import GrowthField
from stemsolver.problem.stem import Stem

LAW = Clinging(gamma=6.0, delta0=0.08)
MODEL = Model(beta=1.2, kappa=0.9, clinging=LAW)


def bent_stem(dim: int) -> Stem:
    """A stem bending in every coordinate, grown on for 0.4 past its initial length."""
    if dim == 2:
        curve = CurveStem(lambda u: np.stack((0.3 * np.sin(2 * u), u), axis=1), 0.0, 1.0)
    else:
        curve = CurveStem(lambda u: np.stack((0.3 * np.sin(2 * u), 0.2 * u ** 2, u), axis=1), 0.0, 1.0)
    k, h = curve.discretize(0.02)
    stem = Stem(k, h, 0.02)
    stem.t += 0.4
    return stem


def lift(v: np.ndarray) -> np.ndarray:
    """Vectors (x, y) of the plane as (x, 0, y) in space."""
    return np.stack((v[..., 0], np.zeros(v.shape[:-1]), v[..., 1]), axis=-1)


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b in space; in the plane the component of the spatial product of the lifted vectors along
    -e_y (counter-clockwise positive)."""
    if a.shape[-1] == 3:
        return np.cross(a, b)
    return -np.cross(lift(a), lift(b))[..., 1]


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("effects", [("gravity",), ("clinging",), ("gravity", "clinging")], ids="+".join)
def test_psi_holds_the_terms_of_the_effects_of_the_run(effects, dim):
    stem = bent_stem(dim)
    mid = stem.midpoints()
    # a ball just off the stem: its boundary passes within delta0 of a few midpoints
    centre = mid[25] + 0.33 * np.eye(dim)[0]
    field = DistanceField((Disc(tuple(centre), 0.3),))
    psi = GrowthField(MODEL, frozenset(effects), field, dim).weighted(stem)

    def potential(x):  # psi = eta(d) of Section 7, written out
        d = np.maximum(field.sdist(x)[0], 0.0)
        return LAW.gamma * (1.0 - np.exp(-np.minimum(d, LAW.delta0)))

    distance = field.sdist(mid)[0]
    near = distance < LAW.delta0
    assert 2 <= near.sum() < stem.n // 2 and np.all(np.abs(distance - LAW.delta0) > 1e-4)
    step = 1e-6
    grad = np.stack([(potential(mid + step * e) - potential(mid - step * e)) / (2 * step) for e in np.eye(dim)],
                    axis=1)
    up = np.eye(dim)[-1]
    bracket = np.zeros(psi.shape)
    if "gravity" in effects:
        bracket += MODEL.kappa * cross(stem.k, np.broadcast_to(up, stem.k.shape))
    if "clinging" in effects:
        bracket += cross(grad, stem.k)
    weight = np.exp(-MODEL.beta * stem.age) * stem.h
    expected = bracket * (weight if dim == 2 else weight[:, None])
    np.testing.assert_allclose(psi, expected, rtol=1e-6, atol=1e-9)
    assert np.abs(expected).max() > 0.1 * weight.max()


def test_at_exactly_delta0_grad_psi_vanishes():
    """eta is constant from d = delta0 on (Section 7), so a midpoint at exactly delta0 (every number
    below is a binary fraction: the distance is delta0 to the last bit) feels no clinging and is not
    counted among the points where grad psi was evaluated; just inside delta0 it does and is.  The
    obstacle is a union with a second disc close to another midpoint, so that the broad phase has
    to evaluate the distance at the first one."""
    law = Clinging(gamma=4.0, delta0=0.0625)
    model = Model(beta=0.0, kappa=0.0, clinging=law)
    stem = Stem(np.array([[1.0, 0.0]] * 4), np.full(4, 0.25), 0.25)
    mid = stem.midpoints()
    close = 2 ** -7
    other = Disc((mid[3, 0], mid[3, 1] - 0.5 - close), 0.5)
    for gap, felt in ((law.delta0, 0), (law.delta0 - 2 ** -10, 1)):
        obstacle = Union((Disc((mid[1, 0], mid[1, 1] - 0.5 - gap), 0.5), other))
        distance = obstacle.sdist(mid)[0]
        assert distance[1] == gap and distance[3] == close and np.all(distance[[0, 2]] > law.delta0)
        growth = GrowthField(model, frozenset({"clinging"}), DistanceField((obstacle,)), 2)
        psi = growth.weighted(stem)
        assert growth.work.psi_evaluations == felt + 1
        # n = (0, 1) at the midpoints, k = (1, 0): n x k = -1, weight ell = 0.25
        g = law.gamma * np.exp(-np.array([gap, close])) * 0.25
        np.testing.assert_allclose(psi, [0.0, -felt * g[0], 0.0, -g[1]], rtol=1e-14)
