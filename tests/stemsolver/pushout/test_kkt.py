"""The push-out computes the minimiser of the nonlinear discrete problem (mino)-(const3), (pig).

- KKT of the nonlinear problem on every contact step of Simulations 1 and 2: every
  node is outside up to the tolerance (feasibility), every node carrying mass of
  mu_k is on the boundary to 0.02 ds^2 (complementarity, (suppm), (423)), mu >= 0,
  and the support of mu lies in the recorded contact set chi.  Between nodes the
  polygon cuts a disc of radius r by at most the sagitta ds^2 / (8 r) of a chord
  whose ends are on the boundary.  Phi is evaluated here
  with each obstacle's own signed distance, not the solver's query.
- On stems captured just before a push-out, P(t_k-): the same omega and energy as
  scipy's SLSQP applied to the exact-rotation problem, min (E3)/(E33) subject to
  Phi_i(P_j(omega)) >= 0 at every node with P(omega) by (pig), written here
  independently (scipy's Rotation in space), to 1e-6 relative.
- (ol3) as it is stated: one linearised round leaves a depth C E_before^2, with C
  bounded over three resolutions.
"""
from __future__ import annotations

import copy
from types import SimpleNamespace
import dataclasses

import numpy as np
import pytest

from stemsolver import Simulation, SolverOptions
from stemsolver.problem.paper import simulation1, simulation2
from stemsolver.pushout.sqp import PushOut

from tests.stemsolver.pushout.pushout_oracle import slsqp_exact
from tests.stemsolver.paper_scenes import run_simulation1, run_simulation2


SUPPORT = 0.02  # mass of mu_k only within SUPPORT * ds^2 of the boundary


def chord_depth(P: np.ndarray, disc) -> float:
    """The deepest point of the polygon's segments inside a disc (closest point of each segment)."""
    c, a, d = np.asarray(disc.center), P[:-1], np.diff(P, axis=0)
    t = np.clip(np.sum((c - a) * d, axis=1) / np.sum(d * d, axis=1), 0.0, 1.0)
    return float(disc.radius - np.linalg.norm(a + t[:, None] * d - c, axis=1).min())


def node_distance(P: np.ndarray, obstacles) -> np.ndarray:
    """Phi at the nodes 1..n, the nearest obstacle's own signed distance."""
    return np.min([o.sdist(P[1:])[0] for o in obstacles], axis=0)


CASES = [(name, ds, scheme) for name in ("simulation1", "simulation2") for ds in (0.02, 0.01)
         for scheme in ("rotation", "midpoint")]


@pytest.mark.parametrize("name, ds, scheme", CASES)
def test_kkt_of_the_nonlinear_problem_on_every_contact_step(name, ds, scheme):
    if name == "simulation1":
        run, obstacles = run_simulation1(1.2, ds, scheme=scheme), simulation1(1.2)[0].obstacles
    else:
        run, obstacles = run_simulation2(7.0, ds, scheme=scheme), simulation2(7.0)[0].obstacles
    assert run.summary.status == "completed", run.summary.message
    tol = SolverOptions().pushout_tol * ds ** 2
    contact_steps = 0
    for rec in run.records[1:]:
        phi = node_distance(rec.P, obstacles)
        assert phi.min() >= -tol, f"step {rec.step}: a node {-phi.min():.3g} inside"
        for disc in obstacles:  # between nodes on the boundary a chord of length ds cuts the sagitta
            assert chord_depth(rec.P, disc) <= ds ** 2 / (8 * disc.radius) * (1 + 1e-6) + tol
        assert np.all(rec.mu >= 0)
        carrying = rec.chi[rec.mu > 0]
        if carrying.size == 0:
            continue
        contact_steps += 1
        assert np.abs(phi[carrying - 1]).max() <= SUPPORT * ds ** 2, f"step {rec.step}: mu off the boundary"
        on_boundary = set(np.flatnonzero(np.abs(phi) <= tol) + 1)
        assert set(carrying) <= on_boundary, f"step {rec.step}: mu outside chi"
        assert set(rec.chi) == on_boundary, f"step {rec.step}: chi is not the contact set"
    assert contact_steps > 0.2 * len(run.records)


def captured(scene, model, options, t_min: float):
    """P(t_k-) of the first push-out after t_min with a penetrating node, the stem after it, and the
    push-out's result (omega_k, mu_k at the nodes, E before and after, J)."""
    sim = Simulation(scene, model, options)
    found = []

    class Spy(PushOut):
        def keep(self, stem, call, done):
            breakdown = super().keep(stem, call, done)
            if not found and stem.t >= t_min and done.E_before > 0:
                before = copy.deepcopy(stem)
                before.k, before.k_ext = call[0], call[1]
                full = self.again()  # the same rounds from the kept arguments, with the masses of mu_k
                found.append((before, copy.deepcopy(stem), SimpleNamespace(
                    omega=full.omega[:, 0] if stem.dim == 2 else full.omega, mu=full.mass, E_before=full.E_before,
                    E_after=full.E_after, energy=full.energy)))
            return breakdown

    sim.push_out.__class__ = Spy
    sim.steps_per_call = 1  # a compiled call a step: every push-out is kept
    for _ in sim.steps():
        if found:
            break
    assert found, "no push-out after t_min"
    return found[0] + (sim,)


def test_push_out_is_the_exact_minimiser_in_the_plane():
    """Simulation 2 (gamma = 4) at ds = 0.04, t >= 3.8: some 100 segments, pressing on the large disc."""
    scene, model = simulation2(4.0)
    before, after, out, _ = captured(scene, model, SolverOptions(ds=0.04, T=4.2, scheme="rotation"), t_min=3.8)
    omega, energy = slsqp_exact(before, scene.obstacles, model)
    np.testing.assert_allclose(out.omega, omega, rtol=0, atol=1e-6 * np.abs(omega).max())
    assert out.energy == pytest.approx(energy, rel=1e-6)
    assert np.count_nonzero(out.mu) >= 1


def test_one_linearised_round_squares_the_depth_ol3():
    """(ol3), (pen1), (gpg): one linearised round misses the boundary by C E_before^2, C bounded in ds.

    At the nodes the round puts on the boundary in its linearisation (those carrying mass of mu),
    the exact rotation (pig) leaves them |Phi| = O(|omega|^2) = O(E^2) off it (the remainder of
    (gom'), (gpg) with (omes)), which bounds the depth left.  The stems are Simulation 2's
    (gamma = 7) at its first impact on the small disc."""
    constants = []
    for ds in (0.04, 0.02, 0.01):
        scene, model = simulation2(7.0)
        options = SolverOptions(ds=ds, T=2.0, scheme="rotation")
        before, _, out, sim = captured(scene, model, options, t_min=0.0)
        stem = copy.deepcopy(before)
        one = PushOut(sim.field, model, dataclasses.replace(options, pushout_max_iter=1))(stem)
        assert one.E_before == pytest.approx(out.E_before) and one.E_before > 0.1 * ds
        carrying = np.flatnonzero(one.mu > 0)
        assert carrying.size > 0
        miss = np.abs(node_distance(stem.nodes(), scene.obstacles)[carrying - 1]).max()
        assert one.E_after <= miss
        constants.append(miss / one.E_before ** 2)
    constants = np.array(constants)
    assert np.all(constants > 0), constants  # measured: C = 38.1 at all three resolutions
    assert constants.max() <= 1.2 * constants.min(), constants
