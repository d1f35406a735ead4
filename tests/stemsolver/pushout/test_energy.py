"""The push-out's energy (E3)/(E33) and its program without a violated constraint, from their
definitions: J(omega) = 1/2 sum_l ell_l e^{beta (t - sigma_l)} omega_l . W_l omega_l with
W_l = c1 k_l k_l^T + c2 (I - k_l k_l^T) (W = c2 in the plane), and omega = 0 where nothing
needs pushing."""
from __future__ import annotations

import numpy as np
import pytest

from stemsolver.pushout.dual import constraint_sums, energy, energy_metric, working_set
from stemsolver.problem.model import Model
from stemsolver.problem.stem import Stem

from tests.stemsolver.pushout.rows import linearise

MODEL = Model(beta=1.4, c1=0.3, c2=1.7)


def stem_of(dim: int, n: int = 40) -> Stem:
    rng = np.random.default_rng(dim)
    k = rng.normal(size=(n, dim)) + 1.5
    stem = Stem(k / np.linalg.norm(k, axis=1, keepdims=True), np.full(n, 0.05), 0.05)
    stem.t += 0.5
    return stem


@pytest.mark.parametrize("dim", [2, 3])
def test_the_energy_is_e33(dim):
    stem = stem_of(dim)
    omega = np.random.default_rng(7).normal(size=(stem.n, 1 if dim == 2 else 3))
    weight = stem.lengths * np.exp(MODEL.beta * stem.age)
    if dim == 2:
        quadratic = MODEL.c2 * omega[:, 0] ** 2
    else:
        kk = np.einsum("lp,lq->lpq", stem.k, stem.k)
        W = MODEL.c1 * kk + MODEL.c2 * (np.eye(3) - kk)
        quadratic = np.einsum("lp,lpq,lq->l", omega, W, omega)
    expected = 0.5 * np.sum(weight * quadratic)
    got = energy(omega, energy_metric(stem, stem.lengths, MODEL), stem.lengths, stem.age, MODEL.beta)
    assert got == pytest.approx(expected, rel=1e-13)


@pytest.mark.parametrize("dim", [2, 3])
def test_the_energy_of_stiff_old_segments_is_e33(dim):
    """The stiffest weights a run accepts (beta T up to 709.8, ``Model.validate``): at the root beta (t - sigma)
    is 709.5, where e^{-beta (t - sigma)} is below the least normal number (its reciprocal would overflow)
    and the energy takes e^{beta (t - sigma)} itself.  Each segment turns by e^{-beta (t - sigma) / 2} times
    a number of order 1 (1e-154 at the root), so each adds an energy of order ell; (E33) in logarithms
    is the reference.  Segments 0.002 apart make the window of underflow without overflow (beta (t - sigma)
    from 708.4 to 709.8) hold several of them."""
    rng = np.random.default_rng(dim)
    k = rng.normal(size=(1000, dim)) + 1.5
    stem = Stem(k / np.linalg.norm(k, axis=1, keepdims=True), np.full(1000, 0.002), 0.002)
    stem.t += 0.5
    model = Model(beta=709.5 / stem.age.max(), c1=0.3, c2=1.7)
    exponent = model.beta * stem.age
    omega = rng.normal(size=(stem.n, 1 if dim == 2 else 3)) * np.exp(-exponent / 2)[:, None]
    assert np.count_nonzero(np.exp(-exponent) < np.finfo(float).tiny) >= 2  # the oldest segments' decay underflows
    if dim == 2:
        quadratic = model.c2 * omega[:, 0] ** 2
    else:
        kk = np.einsum("lp,lq->lpq", stem.k, stem.k)
        quadratic = np.einsum("lp,lpq,lq->l", omega, model.c1 * kk + model.c2 * (np.eye(3) - kk), omega)
    expected = 0.5 * np.sum(stem.lengths * np.exp(exponent + np.log(quadratic)))
    got = energy(omega, energy_metric(stem, stem.lengths, model), stem.lengths, stem.age, model.beta)
    assert got == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("dim", [2, 3])
def test_without_a_violated_constraint_nothing_is_pushed(dim):
    stem = stem_of(dim)
    C, D = linearise(stem.k, stem.lengths, np.zeros(stem.n if dim == 2 else (stem.n, 3)))
    node = np.array([5, 12, 30])
    normal = np.tile(np.eye(dim)[0], (3, 1))
    b = np.array([-0.1, -0.2, 0.0])  # every constraint holds at omega = 0
    metric = energy_metric(stem, stem.lengths, MODEL)
    _, y, z = constraint_sums(C, D, metric, stem.lengths, np.zeros((stem.n, 1 if dim == 2 else 3)), node, normal)
    work, G, mu, omega, feasible = working_set(C, D, metric, node, normal, b, y, z, np.zeros(3, dtype=bool),
                                               -b)  # Phi = -b: omega^m = 0
    assert feasible and len(work) == 0 and not mu.any()
    assert G.shape == (0, 0)  # the Gram matrix of the empty working set
    assert omega.shape == (stem.n, 1 if dim == 2 else 3) and not omega.any()
