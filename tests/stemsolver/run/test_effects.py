"""A run computes only the effects its scene and model call for (issue 2, item 2).

Shown with the run's counters (``summary.counters``: ``distance_evaluations_i``,
``psi_evaluations``, ``qp_solves``) and, for gravity, a spy on the growth field:
each skipped effect costs nothing, and the run that skips it grows the same
curve as the run forced to compute it at zero strength (a ``Simulation`` given
the effect; for contact, a push-out at every step, counted by a spy, with a candidate
margin that reaches every obstacle: it evaluates every distance there is and leaves the stem
where nothing penetrates).
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from stemsolver import Clinging, Disc, Model, Scene, Simulation, SolverOptions, StraightStem, active_effects, simulate
from stemsolver.regular.forces import GrowthField
from stemsolver.problem.paper import SIM1_LEFT, simulation1

from tests.stemsolver.paper_scenes import SIM2_DISCS

DS = 0.02
TILTED = StraightStem(0.3, (1.0, 1.0))
FAR = Disc((6.0, 2.0), 0.5)  # the stem of TILTED never comes within 3 of it before T = 2


def options(T: float = 2.0) -> SolverOptions:
    return SolverOptions(ds=DS, T=T)


class Counted:
    """A push-out operator that counts its push-outs, each kept once (its other attributes are the operator's)."""

    def __init__(self, push_out):
        self.push_out, self.calls = push_out, 0

    def keep(self, stem, call, done):
        self.calls += 1
        return self.push_out.keep(stem, call, done)

    def __getattr__(self, name):
        return getattr(self.push_out, name)


def run_forced(scene: Scene, model: Model, force: tuple[str, ...], T: float = 2.0):
    """The run that evaluates the effects ``force`` even where the scene and model make them vanish;
    a forced contact has a candidate margin (contact_margin = 300: 6 here) that reaches every obstacle,
    so the broad phase rules none out, and a push-out that counts its calls (``run.push_outs``)."""
    opts = replace(options(T), contact_margin=300.0) if "contact" in force else options(T)
    sim = Simulation(scene, model, opts, effects=active_effects(scene, model) | set(force))
    sim.push_out, sim.steps_per_call = Counted(sim.push_out), 1  # a compiled call a step: every push-out kept
    run = sim.run()
    run.push_outs = sim.push_out.calls
    return run


def final_curve(run) -> np.ndarray:
    assert run.summary.status == "completed"
    return run.records[-1].P


def test_no_obstacles_no_distance_and_no_qp():
    vine = Model(beta=2.0, kappa=1.0, clinging=Clinging(7.0, 0.05))
    counters = simulate(Scene(TILTED), vine, options()).summary.counters
    assert counters["distance_evaluations"] == 0
    assert counters["qp_solves"] == 0
    assert counters["psi_evaluations"] == 0


def test_skipped_contact_equals_contact_at_zero_strength():
    """No obstacle in reach: the forced run queries every node at every step's push-out, to no effect."""
    tree = Model(beta=0.5, kappa=1.0)
    free = simulate(Scene(TILTED), tree, options())
    far = simulate(Scene(TILTED, (FAR,)), tree, options())
    forced = run_forced(Scene(TILTED, (FAR,)), tree, ("contact",))
    assert far.summary.counters["distance_evaluations_0"] == 0
    assert far.summary.counters["qp_solves"] == 0
    assert forced.summary.counters["distance_evaluations_0"] > 0
    assert forced.push_outs == forced.summary.steps and forced.summary.counters["qp_solves"] == 0
    np.testing.assert_array_equal(final_curve(far), final_curve(free))
    np.testing.assert_array_equal(final_curve(forced), final_curve(free))


def test_a_tree_stem_never_evaluates_psi_and_equals_clinging_at_zero_strength():
    """Simulation 1 at the disc (1.2, 1.5): the stem touches it, so the forced run evaluates psi near it."""
    scene, tree = simulation1(SIM1_LEFT)
    skipped = simulate(scene, tree, options(T=3.0))
    zero = Model(beta=tree.beta, kappa=tree.kappa, clinging=Clinging(0.0, 0.05))
    forced = run_forced(scene, zero, ("clinging",), T=3.0)
    assert skipped.summary.counters["qp_solves"] > 0, "the stem does meet the obstacle"
    assert skipped.summary.counters["psi_evaluations"] == 0
    assert forced.summary.counters["psi_evaluations"] > 0
    np.testing.assert_array_equal(final_curve(forced), final_curve(skipped))


def test_a_far_obstacle_costs_no_distance_evaluations():
    """Simulation 2 (gamma = 4: the vine meets both discs by t = 6) with a third disc far from
    every node: it is never evaluated (the broad phase bounds it beyond delta0 and beyond a
    step's reach), the two near discs are."""
    vine = Model(beta=2.0, kappa=1.0, clinging=Clinging(4.0, 0.05))
    stem = StraightStem(0.1, (0.0, 1.0))
    near = simulate(Scene(stem, SIM2_DISCS), vine, options(T=6.0))
    with_far = simulate(Scene(stem, SIM2_DISCS + (FAR,)), vine, options(T=6.0))
    counters = with_far.summary.counters
    assert counters["distance_evaluations_2"] == 0
    assert counters["distance_evaluations_0"] > 0 and counters["distance_evaluations_1"] > 0
    assert counters["psi_evaluations"] == near.summary.counters["psi_evaluations"] > 0
    np.testing.assert_array_equal(final_curve(with_far), final_curve(near))


def test_gravity_at_kappa_zero_is_skipped_and_equals_gravity_at_zero_strength(monkeypatch):
    calls = []  # the steps whose regular step was asked to evaluate Psi
    forces = GrowthField.forces

    def spy(self):
        kappa, gamma, delta0, clinging, active = forces(self)
        if active:
            calls.append((kappa, clinging))
        return kappa, gamma, delta0, clinging, active

    monkeypatch.setattr(GrowthField, "forces", spy)
    weightless = Model(beta=0.5, kappa=0.0)
    skipped = simulate(Scene(TILTED), weightless, options())
    assert "gravity" not in skipped.summary.effects and not calls
    forced = run_forced(Scene(TILTED), weightless, ("gravity",))
    assert "gravity" in forced.summary.effects and len(calls) >= forced.summary.steps  # every step
    assert set(calls) == {(0.0, False)}  # gravity at kappa = 0, no clinging
    np.testing.assert_array_equal(final_curve(forced), final_curve(skipped))
    np.testing.assert_allclose(final_curve(skipped)[-1], [np.sqrt(2.0), np.sqrt(2.0)], rtol=1e-12)


@pytest.mark.parametrize("gamma", [0.0, 7.0])
def test_clinging_only_near_obstacles(gamma):
    """psi is evaluated only at points within delta0 of an obstacle: a vine that grows away
    from the only disc evaluates it nowhere, at any strength."""
    vine = Model(beta=2.0, kappa=1.0, clinging=Clinging(gamma, 0.05))
    run = run_forced(Scene(TILTED, (Disc((-1.0, 0.5), 0.3),)), vine, ("clinging",))
    assert run.summary.counters["psi_evaluations"] == 0
