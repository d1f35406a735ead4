"""The catalogue of hard cases (issue 5): each ``conf/experiment/hard/*`` run to its end.

Every case either completes with all invariants held or stops with status
``breakdown`` and a diagnosis; none produces NaN, a huge rotation or a node
inside an obstacle (``check_run``).  Warnings (overflow, invalid values) are errors.
"""
from __future__ import annotations

import re

import numpy as np
import pytest

from stemsolver import Run, Simulation, StepBlock, simulate
from stemsolver.run.records import joined
from stemsolver.shapes.field import DistanceField
from stemsolver.run.outcomes import outcome_measures

from tests.hard.conftest import check_run, hard_case, turns

pytestmark = pytest.mark.filterwarnings("error")


def run_checked(name, *overrides):
    scene, model, options = hard_case(name, *overrides)
    run = simulate(scene, model, options)
    check_run(run, scene, options)
    return run, scene, options


@pytest.mark.parametrize("ds", [0.02, 0.01, 0.005])
def test_breakdown_on_the_axis_stops_at_the_contact_before_any_rotation(ds):
    """(B), Remark 5: the stem meets the disc at (0, 1) perpendicularly; the rows vanish."""
    run, _, options = run_checked("breakdown", f"solver.ds={ds}")
    summary = run.summary
    assert summary.status == "breakdown"
    assert summary.t_end == pytest.approx(1 + ds)
    assert "(B)" in summary.message and f"t = {1 + ds:.6g}" in summary.message
    assert re.search(r": the constraint rows vanish or cancel: no rotation moves the penetrating nodes out \(B\); "
                     rf"deepest node s = {1 + ds:.4g} at depth {ds:.3g}, row norm ", summary.message), summary.message
    where = summary.breakdown
    assert where["s"] == pytest.approx(1 + ds) and where["depth"] == pytest.approx(ds)
    np.testing.assert_allclose(where["point"], [0.0, 1 + ds], atol=1e-12)
    assert where["row_norm"] < 1e-12
    assert all(np.all(rec.omega == 0) for rec in run.records), "no rotation is applied before the diagnosis"
    assert np.all(run.records[-1].P[:, 0] == 0)


def test_breakdown_already_at_the_initial_time_stops_at_the_first_step():
    """Theorem 1 assumes (B) fails at t0: a straight stem whose tip starts on the disc, perpendicular."""
    run, _, options = run_checked("breakdown", "scene.stem.length=1.0")
    assert run.summary.status == "breakdown" and run.summary.steps == 1
    assert run.summary.t_end == pytest.approx(1 + options.ds)


def test_grazing_disc_is_touched_without_being_pushed():
    run, _, _ = run_checked("grazing")
    assert run.summary.status == "completed"
    assert sum(len(rec.chi) > 0 for rec in run.records) > 10, "the tangent disc is in the contact set"
    assert all(rec.mu_mass == 0 and np.all(rec.omega == 0) for rec in run.records)
    assert np.all(run.records[-1].P[:, 0] == 0), "the stem stays on its straight path"


def test_grazing_overlap_is_pushed_out_in_proportion_to_its_depth():
    """Lemma 3 (omes): ||omega|| <= 2 C0 E; for a small overlap the push-out is linear in E."""
    ratios, tips = [], []
    for overlap in (1e-6, 1e-4):
        run, _, _ = run_checked("grazing", f"scene.obstacles.0.radius={0.5 + overlap}")
        assert run.summary.status == "completed"
        pushed = [rec for rec in run.records if rec.E_before > 0]
        assert max(rec.E_before for rec in pushed) == pytest.approx(overlap, rel=1e-6)
        ratios.append(max(rec.omega_L2 / rec.E_before for rec in pushed))
        tips.append(run.records[-1].tip[0] / overlap)
    assert ratios[0] == pytest.approx(ratios[1], rel=1e-6) and ratios[0] < 2
    assert tips[0] == pytest.approx(tips[1], rel=0.2) and tips[0] < 0, "pushed away from the disc, to the left"


def test_tip_starting_on_the_boundary_slides_along_it():
    run, scene, _ = run_checked("tip_on_boundary")
    assert abs(scene.obstacles[0].sdist(run.records[0].P[-1:])[0][0]) < 1e-12
    assert run.summary.status == "completed"
    first = run.records[1]
    assert first.E_before > 0 and first.mu_mass > 0, "the first step already pushes"
    assert max(turns(rec).max(initial=0.0) for rec in run.records) < 0.1


@pytest.mark.parametrize("ds", [0.02, 0.01])
def test_two_contacts_at_once_in_a_narrow_gap(ds):
    run, scene, _ = run_checked("two_contacts", f"solver.ds={ds}")
    assert run.summary.status == "completed"
    field = DistanceField(scene.obstacles)
    both = 0
    for rec in run.records:
        pushing = rec.chi[rec.mu > 0]
        both += len(set(field.sdist(rec.P[pushing])[2].tolist())) == 2
    assert both >= 10, "mu > 0 on both discs in the same step"
    assert run.records[-1].tip[1] > 2.4, "the stem got through the gap"


def test_stiff_weights_solve_every_dual_to_tolerance(dual_spy):
    """beta = 5, T = 10: weights e^{beta (t - s)} up to e^{50}; the whitened duals stay exact."""
    run, _, options = run_checked("stiff_weights", "solver.ds=0.05")
    assert run.summary.status == "completed"
    late = [rec for rec in run.records if rec.t > 9.5 and rec.mu_mass > 0]
    assert late and 5.0 * (late[-1].t - options.ds) > np.log(1e20), "contacts while the weights span 20 decades"
    assert len(dual_spy.residuals) > 100 and dual_spy.worst() < 1e-9
    assert all(np.isfinite(rec.energy) for rec in run.records)


@pytest.mark.slow
def test_stiff_weights_at_the_default_grid(dual_spy):
    run, _, _ = run_checked("stiff_weights")
    assert run.summary.status == "completed"
    assert dual_spy.worst() < 1e-9


def test_long_free_growth_keeps_unit_tangents_and_exact_length():
    run, _, _ = run_checked("long_free")
    assert run.summary.status == "completed" and run.records[-1].t == 30.0
    assert max(rec.k_drift for rec in run.records) < 1e-10
    assert run.records[-1].length == pytest.approx(30.0, abs=1e-10)


@pytest.mark.parametrize("ds", [0.05, pytest.param(0.01, marks=pytest.mark.slow)])
def test_long_clinging_run_keeps_unit_tangents_and_exact_length(ds):
    run, scene, _ = run_checked("long_cling", f"solver.ds={ds}")
    assert run.summary.status == "completed" and run.records[-1].t == 30.0
    assert max(rec.k_drift for rec in run.records) < 1e-10
    assert run.records[-1].length == pytest.approx(30.0, abs=1e-10)
    assert outcome_measures(run.records[-1].P, scene.obstacles)["clings_0"]


@pytest.mark.parametrize("ds", [0.02, 0.01])
def test_square_corner_with_a_discontinuous_normal(ds):
    run, scene, _ = run_checked("square", f"solver.ds={ds}")
    assert run.summary.status == "completed"
    touched = [rec for rec in run.records if len(rec.chi)]
    assert len(touched) > 20
    P = run.records[-1].P
    assert P[-1, 0] > 1.3 + 0.5, "the stem left the square past its corner (1.3, 0.9)"
    under = P[(P[:, 0] > 0.7) & (P[:, 0] < 1.3)]
    assert np.all(under[:, 1] <= 0.9 + 1e-6), "under the bottom face, never through it"


def test_vine_winds_at_least_twice_around_the_disc():
    run, scene, _ = run_checked("winding")
    assert run.summary.status == "completed"
    outcome = outcome_measures(run.records[-1].P, scene.obstacles)
    assert abs(outcome["winding_0"]) >= 2 * 2 * np.pi and outcome["clings_0"]


@pytest.mark.slow
def test_fine_grid_is_stable_and_costs_linearly_per_step():
    """Simulation 2 at ds = 1e-3 (7900 steps, up to 8000 nodes): completes, and its work is O(N)
    per step, counted (the wall time is measured by ``benchmarks/cost_per_step.py``).

    The exact distance evaluations of a step per node and per push-out round (the round's
    constraints, and the clinging query of the regular step), and the push-out rounds of the
    contact steps, have medians over N > 4000 within twice those over 1000 < N <= 4000: no
    superlinear term in N, whatever the contact does.
    """
    scene, model, options = hard_case("fine_grid")
    sim = Simulation(scene, model, options)
    records, evaluations = [], []
    for record in sim.steps():
        records.append(record)
        evaluations.append(sim.work.counters()["distance_evaluations"])
    run = Run(sim.summary, records, joined([StepBlock.of([record]).columns() for record in records]))
    check_run(run, scene, options)
    assert run.summary.status == "completed"
    recs = records[1:]
    n = np.array([len(rec.P) - 1 for rec in recs])
    rounds = np.array([rec.pushout_iterations for rec in recs])
    distances = np.diff(evaluations) / (n * (rounds + 1))
    low, high = (n > 1000) & (n <= 4000), n > 4000
    contact = rounds > 0
    for work, steps in ((distances, n > 0), (rounds, contact)):
        assert np.median(work[high & steps]) < 2 * np.median(work[low & steps])