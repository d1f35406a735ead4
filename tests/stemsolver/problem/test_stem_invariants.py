"""Exact invariants of the ``rotation`` scheme: unit tangents and the segment lengths (PP).

Every update of the tangents (the regular operator (41), the push-out (pig)) is
an exact rotation, so |k| = 1 holds to rounding at every step, and the nodes
P_{i+1} - P_i = ell_i k_i have the lengths of (PP): ell_i = h_i for alpha = inf,
and for finite alpha the whole grown part has the length
int_0^t (1 - e^{-alpha (t - sigma)}) d sigma = t - (1 - e^{-alpha t}) / alpha.
"""
from __future__ import annotations

import numpy as np
import pytest

from stemsolver import Model, Scene, Simulation, SolverOptions, StraightStem
from stemsolver.problem.initial import segment_params

from stemsolver.problem.paper import simulation1, simulation2

ROUNDING = 1e-12


def rotation(T: float) -> SolverOptions:
    return SolverOptions(ds=0.02, T=T, scheme="rotation")


def scenes():
    """Runs with every operator at work: gravity and contact (Simulation 1), clinging too (Simulation 2)."""
    return {
        "simulation1": (*simulation1(1.2), rotation(3.0)),
        "simulation2": (*simulation2(7.0), rotation(3.0)),
        "simulation2_elongation": (*simulation2(7.0, alpha=4.0), rotation(3.0)),
        "tilted_3d": (Scene(StraightStem(0.3, (1.0, 0.5, 1.0))), Model(beta=0.5, kappa=1.0), rotation(2.0)),
    }


@pytest.fixture(scope="module", params=list(scenes()))
def stepped(request):
    """Per step: (t, |k| of every segment, the nodes P) of one scene's run."""
    scene, model, options = scenes()[request.param]
    sim = Simulation(scene, model, options)
    states = [(rec.t, np.linalg.norm(sim.stem.k, axis=1), rec.P) for rec in sim.steps()]
    assert sim.summary.status == "completed"
    return model, options, states


def test_tangents_are_unit_vectors_at_every_step(stepped):
    _, _, states = stepped
    drift = max(np.abs(norms - 1.0).max() for _, norms, _ in states)
    assert drift < ROUNDING


def test_segment_lengths_are_exact_at_every_step(stepped):
    model, options, states = stepped
    for t, _, P in states:
        ell = np.linalg.norm(np.diff(P, axis=0), axis=1)
        if np.isinf(model.alpha):
            np.testing.assert_allclose(ell, segment_params(t, options.ds), rtol=0, atol=ROUNDING)
        else:
            a = model.alpha
            assert ell.sum() == pytest.approx(t + np.expm1(-a * t) / a, rel=0, abs=ROUNDING)
