"""KKT conditions of the discrete push-out problem (mino)-(const3) on real mid-run configurations.

A spy on the solver's push-out keeps a copy of the stem as the push-out receives
it (after the regular step and the growth, P(t_k-)); the tests then rebuild the
linearised problem from it (scheme ``rotation``, so that the configurations and their
active sets are fixed) with ``dual.constraint_rows``, solve the dual with
``least_distance`` and check, in the physical variables omega:

- dual feasibility mu >= 0;
- primal feasibility Phi_j + (disp)_j >= 0 at every candidate node, with the
  first-order displacement (disp) of node j computed directly as
  sum_{l < j} ell_l n_j . (omega_l x (P_j - M_l));
- complementary slackness: mu_j > 0 only where that constraint is active;
- stationarity: ``omega_from_mu`` (O(n) suffix sums) equals (410) evaluated
  densely, and equals the unwhitened primal minimiser u = B^T mu;
- and, on a small case, the same omega and active set as SLSQP applied to the
  primal problem: min (E33) subject to the linearised constraints.
"""
from __future__ import annotations

import copy

import numpy as np
import pytest
from scipy.optimize import minimize

import stemsolver.solver
from stemsolver import Simulation, SolverOptions
from stemsolver.geometry import spin
from stemsolver.dual import constraint_rows, least_distance, omega_from_mu

from paper_scenes import simulation2

ROUND = 1e-9  # relative: the accuracy of NNLS and of the dual/primal maps in double precision


def captured(scene, model, options, t_min: float, min_candidates: int):
    """(stem, field, model, options) at the first push-out after t_min that has a penetrating
    node and at least ``min_candidates`` candidate constraints."""
    sim = Simulation(scene, model, options)
    real = stemsolver.solver.push_out
    found = []

    def spy(stem, field, *args, **kwargs):
        if not found and stem.t >= t_min:
            phi = field.sdist(stem.nodes()[1:])[0]
            if phi.min() < 0 and np.count_nonzero(phi < options.contact_margin * options.ds) >= min_candidates:
                found.append(copy.deepcopy(stem))
        return real(stem, field, *args, **kwargs)

    stemsolver.solver.push_out = spy
    try:
        for _ in sim.steps():
            if found:
                break
    finally:
        stemsolver.solver.push_out = real
    assert found, "no push-out with enough candidates"
    return found[0], sim.field, model, options


class Linearised:
    """The linearised push-out problem at a captured stem, solved through its dual."""

    def __init__(self, stem, field, model, options):
        self.stem, self.model = stem, model
        self.nodes = stem.nodes()
        phi, normal, _ = field.sdist(self.nodes[1:])
        self.cand = np.flatnonzero(phi < options.contact_margin * options.ds)  # segment index j-1 of node j
        self.phi, self.normal = phi[self.cand], normal[self.cand]
        rows = constraint_rows(stem, model, self.nodes, self.cand + 1, self.normal)
        self.B = rows.reshape(len(self.cand), -1)
        self.mu = least_distance(self.B @ self.B.T, -self.phi)
        mu_nodes = np.zeros(stem.n)
        mu_nodes[self.cand] = self.mu
        normal_nodes = np.zeros((stem.n, stem.dim))
        normal_nodes[self.cand] = self.normal
        self.omega = omega_from_mu(stem, model, self.nodes, mu_nodes, normal_nodes)

    def lever_terms(self) -> np.ndarray:
        """(m, n): n_j . (e x (P_j - M_l)) per unit rotation e, zero for l >= j (dense)."""
        mid = self.stem.midpoints(self.nodes)
        lever = self.nodes[self.cand + 1][:, None, :] - mid[None, :, :]
        turned = spin(np.ones(lever.shape[:2]), lever)  # e x (P_j - M_l) for the unit rotation in the plane
        below = np.arange(self.stem.n)[None, :] < (self.cand + 1)[:, None]
        return np.where(below, np.einsum("mld,md->ml", turned, self.normal), 0.0)

    def displacement(self, omega: np.ndarray) -> np.ndarray:
        """The first-order displacement (disp) of each candidate node along its normal."""
        return self.lever_terms() @ (self.stem.lengths * omega)

    def weights(self) -> np.ndarray:
        """The energy (E33) is 1/2 sum_l weights_l omega_l^2 in the plane."""
        return self.stem.lengths * np.exp(self.model.beta * self.stem.age) * self.model.c2

    def dense_410(self) -> np.ndarray:
        """(410): omega_l = e^{-beta (t - s_l)} W^{-1} sum_{j > l} mu_j (P_j - M_l) x n_j."""
        return np.exp(-self.model.beta * self.stem.age) / self.model.c2 * (self.mu @ self.lever_terms())


@pytest.fixture(scope="module")
def mid_run():
    """Simulation 2 (gamma = 4, ds = 0.02) at t >= 3.76: the vine presses on the large disc
    in the middle and at the tip, two active constraints among some 25 candidates."""
    scene, model = simulation2(4.0)
    options = SolverOptions(ds=0.02, T=4.0, scheme="rotation")
    return Linearised(*captured(scene, model, options, t_min=3.76, min_candidates=10))


def test_dual_and_primal_feasibility(mid_run):
    assert np.all(mid_run.mu >= 0)
    assert np.count_nonzero(mid_run.mu) >= 2
    scale = np.abs(mid_run.phi).max()
    assert np.all(mid_run.phi + mid_run.displacement(mid_run.omega) >= -ROUND * scale)


def test_complementary_slackness(mid_run):
    """mu_j > 0 only where the linearised constraint is active, and some candidates are not."""
    scale = np.abs(mid_run.phi).max()
    slack = mid_run.phi + mid_run.displacement(mid_run.omega)
    assert np.abs(mid_run.mu * slack).max() <= ROUND * scale * mid_run.mu.max()
    assert np.all(slack[mid_run.mu > ROUND * mid_run.mu.max()] <= ROUND * scale)
    assert np.any(slack > 1e3 * ROUND * scale), "the configuration has inactive candidates too"


def test_omega_is_410_of_mu(mid_run):
    np.testing.assert_allclose(mid_run.omega, mid_run.dense_410(), rtol=0, atol=ROUND * np.abs(mid_run.omega).max())


def test_omega_is_the_unwhitened_primal_minimiser(mid_run):
    """u = B^T mu solves the whitened problem; omega_l = u_l / (ell_l e^{beta (t - s_l)} c2)^{1/2}."""
    u = mid_run.B.T @ mid_run.mu
    np.testing.assert_allclose(u / np.sqrt(mid_run.weights()), mid_run.omega, rtol=0,
                               atol=ROUND * np.abs(mid_run.omega).max())


def test_push_out_matches_slsqp_on_a_small_case():
    """Simulation 2 (gamma = 4) at ds = 0.04, t >= 3.8: about 100 segments, 20 candidates, two active.

    SLSQP minimises the energy (E33) over the whitened rotations u_l = weights_l^{1/2} omega_l
    (the same problem; unscaled, the weights e^{beta (t - s)} of the old segments limit SLSQP
    to about 1e-5) subject to the linearised constraints built densely by ``lever_terms``.
    """
    scene, model = simulation2(4.0)
    options = SolverOptions(ds=0.04, T=4.2, scheme="rotation")
    small = Linearised(*captured(scene, model, options, t_min=3.8, min_candidates=5))
    root = np.sqrt(small.weights())
    rows = small.lever_terms() * small.stem.lengths / root
    result = minimize(lambda u: 0.5 * u @ u, np.zeros(small.stem.n), jac=lambda u: u,
                      constraints={"type": "ineq", "fun": lambda u: small.phi + rows @ u, "jac": lambda u: rows},
                      method="SLSQP", options={"ftol": 1e-15, "maxiter": 1000})
    assert result.success, result.message
    omega = result.x / root
    np.testing.assert_allclose(omega, small.omega, rtol=0, atol=ROUND * np.abs(small.omega).max())
    depth = np.abs(small.phi).max()
    active_slsqp = small.phi + rows @ result.x <= ROUND * depth
    active_dual = small.mu > ROUND * small.mu.max()
    np.testing.assert_array_equal(active_slsqp, active_dual)
    assert 2 <= np.count_nonzero(active_dual) < len(small.cand)
