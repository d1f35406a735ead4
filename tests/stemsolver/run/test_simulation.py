"""The simulation's bookkeeping, against what its parts report: each record carries the push-out of its
step (none at step 0), the phase clocks and the QP solves add up in the work, a run's callback sees every
record, and a run ends with a breakdown's diagnosis or with a non-finite tangent's failure."""
from __future__ import annotations

import copy
import dataclasses
import time

import numpy as np
import pytest

from stemsolver import Disc, Model, Scene, Simulation, SolverOptions, StraightStem, simulate
from stemsolver.problem.paper import simulation2
from stemsolver.geometry.vectors import node_sums
from stemsolver.problem.stem import grid_at
from stemsolver.run import solver
from stemsolver.work import PHASES


class Watched:
    """A simulation's push-out operator that keeps each push-out made again from its arguments
    (``PushOut.again``: the standalone rounds, apart from the step's compiled call) and can change the
    stem after it."""

    def __init__(self, push_out, after=None):
        self.push_out, self.after, self.outs = push_out, after, []

    def keep(self, stem, call, done):
        breakdown = self.push_out.keep(stem, call, done)
        self.outs.append(self.push_out.again())
        if self.after is not None:
            self.after(stem, len(self.outs))
        return breakdown

    def __getattr__(self, name):  # tol, given, program, ...: those of the operator
        return getattr(self.push_out, name)


@pytest.mark.parametrize("dim", [2, 3])
def test_each_record_carries_the_push_out_of_its_step_and_the_work_counts_its_rounds(dim):
    """Step 0 has no push-out: no depth, no energy, no rounds and omega zero, of the shape of the plane's or
    space's rotation; every later record has its step's E before and after, energy, rounds and omega_k, those
    of the same push-out made again by the standalone rounds from its arguments; the QP solves are the
    rounds summed; the last record's drift is that of the final tangents."""
    scene, model = simulation2(7.0, dim=dim)
    sim = Simulation(scene, model, SolverOptions(ds=0.05, T=3.0, scheme="rotation"))
    sim.push_out = watched = Watched(sim.push_out)
    sim.steps_per_call = 1  # a compiled call a step: every push-out is kept
    records = list(sim.steps())
    first = records[0]
    n = len(first.P) - 1
    assert (first.E_before, first.E_after, first.energy, first.pushout_iterations) == (0.0, 0.0, 0.0, 0)
    assert first.omega.shape == ((n,) if dim == 2 else (n, 3)) and not first.omega.any()
    assert len(watched.outs) == len(records) - 1
    for record, out in zip(records[1:], watched.outs):
        assert (record.E_before, record.E_after, record.energy, record.pushout_iterations) == (
            out.E_before, out.E_after, out.energy, out.rounds)
        np.testing.assert_array_equal(record.omega, out.omega[:, 0] if dim == 2 else out.omega)
        np.testing.assert_array_equal(record.P, node_sums(out.k, record_lengths(sim, record)))
    rounds = [out.rounds for out in watched.outs]
    assert max(rounds) >= 2 and sim.work.qp_solves == sum(rounds)
    assert records[-1].k_drift == pytest.approx(np.abs(np.linalg.norm(sim.stem.k, axis=1) - 1).max(), abs=1e-16)


def record_lengths(sim, record) -> np.ndarray:
    """The physical segment lengths of the grid of the record's time."""
    return grid_at(record.t, sim.stem.ds, sim.stem.alpha).lengths


def test_the_phase_clocks_of_each_step_are_its_records_and_add_up_in_the_work():
    """The compiled step times its regular step and its push-out with the clock of ``time.perf_counter``:
    each record has both, positive, their sum within the wall time of its step, and the work holds their
    sums over the steps; the effects' seconds (the clinging queries, the Psi steps) lie within the regular
    phase's."""
    sim = Simulation(*simulation2(7.0), SolverOptions(ds=0.05, T=2.0))
    sim.prepare()
    walls, records = [], [sim.record()]
    while sim.steps_made < sim.n_steps:
        clock = time.perf_counter()
        records.append(sim.step())
        walls.append(time.perf_counter() - clock)
    assert sim.ending is None and len(records) > 10
    for record, wall in zip(records[1:], walls):
        assert set(record.seconds) == {"regular", "pushout"}
        assert 0 < record.seconds["regular"] and 0 < record.seconds["pushout"]
        assert record.seconds["regular"] + record.seconds["pushout"] < wall
    assert sim.work.seconds == {phase: sum(record.seconds[phase] for record in records[1:]) for phase in PHASES}
    effects = sim.work.effect_seconds  # gravity and clinging are parts of the regular phase, timed by the same clock
    assert 0 < effects["clinging"] and 0 < effects["gravity"]
    assert effects["clinging"] + effects["gravity"] < sim.work.seconds["regular"]


@pytest.mark.parametrize("scheme", ["rotation", "midpoint", "strang", "euler"])
def test_a_step_is_the_scheme_s_regular_step_then_the_push_out(scheme):
    """The compiled step against its operators stepped one by one from Python: the scheme's regular step
    (``scheme.advance``) and the push-out (``PushOut(stem)``), on copies of the simulation's parts; the same
    tangents, omega_k and E at every step, to the last bit."""
    sim = Simulation(*simulation2(7.0), SolverOptions(ds=0.05, T=2.0, scheme=scheme))
    parts = copy.deepcopy(sim)  # its own stem, growth field, distance field and push-out
    pushed = rounds = 0
    while sim.steps_made < sim.n_steps:
        record = sim.step()
        t = min(parts.t0 + record.step * parts.dt, parts.options.T)
        parts.scheme.advance(parts.stem, parts.growth, t)
        out = parts.push_out(parts.stem)
        np.testing.assert_array_equal(sim.stem.k, parts.stem.k)
        np.testing.assert_array_equal(sim.stem.k_ext, parts.stem.k_ext)
        np.testing.assert_array_equal(record.omega, out.omega)
        assert (record.E_before, record.E_after, record.pushout_iterations) == (out.E_before, out.E_after,
                                                                                out.iterations)
        pushed, rounds = pushed + (out.E_before > 0), rounds + out.iterations
        # the step's weights e^{-beta age} of t_k, made once before its call, are the stem's, not made again
        assert sim.stem.decay(sim.model.beta) is sim.push_out._call[3]
    assert pushed > 5 and sim.work.qp_solves == rounds  # the simulation counts the QP solves of its push-outs
    assert {**sim.work.counters(), "qp_solves": 0} == parts.work.counters()  # the same distances and psi


SCALARS = ("E_before", "E_after", "omega_L2", "omega_Linf", "mu_mass", "energy", "pushout_iterations", "k_drift",
           "length")


def runs_by_steps_per_call(scene, model, options) -> list:
    """The same run made one step a compiled call, seven, and ``STEPS_PER_CALL`` (the default): (simulation,
    records) of each."""
    runs = []
    for per_call in (1, 7, solver.STEPS_PER_CALL):
        sim = Simulation(scene, model, options)
        sim.steps_per_call = per_call
        runs.append((sim, list(sim.steps())))
    return runs


@pytest.mark.parametrize("scheme, dim, forces", [("rotation", 2, True), ("midpoint", 2, True), ("strang", 3, True),
                                                 ("rotation", 2, False)])
def test_steps_made_many_to_a_call_are_the_steps_made_one_to_a_call(scheme, dim, forces):
    """``steps()`` makes its steps in compiled calls of ``steps_per_call`` (``Simulation.block``): every record,
    the state the run ends in, the work it counted, clinging's query bounds and what the next push-out would
    start from (the warm start, the last omega_k and its time, the last rounds made again from their
    arguments) are those of one step a call, to the last bit, for a block that divides the steps or not; with
    gravity and clinging, and without either (no state inside a step to freeze Psi at)."""
    scene, model = simulation2(7.0, dim=dim)
    if not forces:
        model = dataclasses.replace(model, kappa=0.0, clinging=None)
    (one, first), *others = runs_by_steps_per_call(scene, model, SolverOptions(ds=0.05, T=3.0, scheme=scheme))
    assert one.summary.status == "completed" and one.work.qp_solves > 10
    assert one.growth.active == forces
    for sim, records in others:
        assert [(r.step, r.t) for r in records] == [(r.step, r.t) for r in first]
        for mine, theirs in zip(records, first):
            for name in ("P", "chi", "mu", "omega"):
                np.testing.assert_array_equal(getattr(mine, name), getattr(theirs, name))
            assert [getattr(mine, name) for name in SCALARS] == [getattr(theirs, name) for name in SCALARS]
            assert set(mine.seconds) == set(theirs.seconds)
        for name in ("k", "k_ext", "h"):
            np.testing.assert_array_equal(getattr(sim.stem, name), getattr(one.stem, name))
        assert sim.stem.t == one.stem.t and sim.steps_made == one.steps_made
        assert sim.work.counters() == one.work.counters()
        np.testing.assert_array_equal(sim.growth.middle_bounds.middles, one.growth.middle_bounds.middles)
        np.testing.assert_array_equal(sim.growth.middle_bounds.least, one.growth.middle_bounds.least)
        np.testing.assert_array_equal(sim.push_out.warm, one.push_out.warm)
        assert (sim.push_out.last is None) == (one.push_out.last is None)  # none after a push-out of no round
        if one.push_out.last is not None:
            assert sim.push_out.last[0] == one.push_out.last[0]
            np.testing.assert_array_equal(sim.push_out.last[1], one.push_out.last[1])
        mine, theirs = sim.push_out.again(), one.push_out.again()
        for name in ("omega", "k", "mass", "phi"):
            np.testing.assert_array_equal(getattr(mine, name), getattr(theirs, name))
        assert (mine.rounds, mine.warm, mine.E_before) == (theirs.rounds, theirs.warm, theirs.E_before)


def test_a_breakdown_inside_a_call_ends_the_run_where_one_step_a_call_ends_it():
    """A breakdown at a step inside a compiled call of many ends the call there: the same records, summary (its
    clocks aside) and diagnosis as one step a call."""
    scene = Scene(StraightStem(1.0, (0.0, 1.0)), obstacles=(Disc((0.0, 1.5), 0.4),))
    (one, first), *others = runs_by_steps_per_call(scene, Model(), SolverOptions(ds=0.05, T=2.0))
    assert one.summary.status == "breakdown" and 1 < one.steps_made < one.n_steps
    assert one.steps_made % 7 and one.steps_made % solver.STEPS_PER_CALL  # inside a call of either
    for sim, records in others:
        assert dataclasses.replace(sim.summary, seconds=None) == dataclasses.replace(one.summary, seconds=None)
        assert [r.step for r in records] == [r.step for r in first]
        np.testing.assert_array_equal(records[-1].P, first[-1].P)
        for name in ("k", "h", "lengths", "age"):  # the stem on the grid of the breakdown's step
            np.testing.assert_array_equal(getattr(sim.stem, name), getattr(one.stem, name))


def test_a_rotation_out_of_proportion_ends_the_run_with_its_rate_against_its_step_s_depth():
    """(B) by Lemma 3's ratio: with a breakdown rate far below the push-outs' (rad per unit depth), the first
    push-out breaks down, inside a block of steps; the message gives its rotation per unit of the depth E of
    its own record, beyond the rate."""
    run = simulate(*simulation2(7.0), SolverOptions(ds=0.05, T=3.0, breakdown_rate=1e-3))
    last, message = run.records[-1], run.summary.message
    assert run.summary.status == "breakdown" and last.E_before > 0 and run.summary.steps > 1
    assert f"to remove a depth E = {last.E_before:.3g}, " in message and "beyond breakdown_rate = 0.001" in message
    turn = float(message.split("needs a rotation of ")[1].split(" rad")[0])
    rate = float(message.split(", ")[1].split(" rad per unit depth")[0])
    assert rate == pytest.approx(turn / last.E_before, rel=2e-3) and rate > 1e-3


@pytest.mark.parametrize("stop", [5, 6])
def test_a_stop_condition_is_checked_after_every_step(stop):
    """With a stop condition the steps are made one a call: the run stops after the first record it holds for,
    at an odd step as at an even one."""
    sim = Simulation(*simulation2(7.0), SolverOptions(ds=0.05, T=3.0))
    records = list(sim.steps(until=lambda record: record.step >= stop))
    assert [record.step for record in records] == list(range(stop + 1))
    assert sim.summary.status == "stopped" and sim.summary.steps == stop


def test_no_step_is_left_after_the_last():
    sim = Simulation(*simulation2(7.0), SolverOptions(ds=0.05, T=1.5))
    records = list(sim.steps())
    assert sim.steps_made == sim.n_steps == len(records) - 1
    with pytest.raises(RuntimeError, match=f"no step left: the run has made its {sim.n_steps} steps to T = 1.5"):
        sim.step()


def test_each_record_s_figures_are_those_of_its_arrays():
    """The scalars of each record, made in the block with its arrays, are those of the arrays: ||omega||_L2
    with the lengths ell of its time's grid, the largest |omega_l|, the mass of mu, the length of the polygon P."""
    scene, model = simulation2(7.0)
    records = list(Simulation(scene, model, SolverOptions(ds=0.05, T=3.0)).steps())
    assert sum(record.mu_mass > 0 for record in records) > 10
    for record in records:
        ell = grid_at(record.t, 0.05, model.alpha).lengths
        assert record.omega_L2 == pytest.approx(np.sqrt(np.sum(ell * record.omega ** 2)), rel=1e-13, abs=0)
        assert record.omega_Linf == np.abs(record.omega).max()
        assert record.mu_mass == pytest.approx(record.mu.sum(), rel=1e-15, abs=0)
        assert record.length == pytest.approx(np.linalg.norm(np.diff(record.P, axis=0), axis=1).sum(), rel=1e-13)


@pytest.mark.parametrize("dim", [2, 3])
def test_without_contact_every_record_has_no_push_out(dim):
    """A tree stem growing free (no obstacle, so contact is no effect): each step's record has no depth, no
    energy, no rounds and omega zero of the plane's or space's shape, no contact set, and only the regular
    phase's seconds; the nodes are those of the stem's tangents."""
    up = (0.6, 0.8) if dim == 2 else (0.6, 0.0, 0.8)
    sim = Simulation(Scene(StraightStem(0.2, up)), Model(beta=0.5, kappa=1.0), SolverOptions(ds=0.05, T=1.0))
    records = list(sim.steps())
    assert "contact" not in sim.effects and len(records) > 10
    for record in records[1:]:
        n = len(record.P) - 1
        assert (record.E_before, record.E_after, record.energy, record.pushout_iterations) == (0.0, 0.0, 0.0, 0)
        assert record.omega.shape == ((n,) if dim == 2 else (n, 3)) and not record.omega.any()
        assert len(record.chi) == len(record.mu) == 0 and record.mu_mass == 0.0
        assert set(record.seconds) == {"regular"}
    np.testing.assert_array_equal(records[-1].P, sim.stem.nodes())
    assert sim.work.qp_solves == 0


def test_without_a_clock_in_the_kernels_the_whole_call_is_the_regular_phase(monkeypatch):
    """Where the C library has no clock for the kernels, the regular phase of a step is the wall time of its
    compiled call, which holds the push-out's as well; in a block of steps, each step's share of the call's."""
    monkeypatch.setattr(solver, "KERNEL_CLOCK", False)
    sim = Simulation(*simulation2(7.0), SolverOptions(ds=0.05, T=2.0))
    sim.prepare()
    while sim.steps_made < sim.n_steps:
        clock = time.perf_counter()
        record = sim.step()
        wall = time.perf_counter() - clock
        assert set(record.seconds) == {"regular", "pushout"}
        assert record.seconds["pushout"] < record.seconds["regular"] < wall
    sim = Simulation(*simulation2(7.0), SolverOptions(ds=0.05, T=2.0))  # in blocks: each step a share of its call
    sim.prepare()
    clock = time.perf_counter()
    records = list(sim.steps())[1:]
    wall = time.perf_counter() - clock
    assert sim.n_steps > 2 * sim.steps_per_call
    whole = sum(record.seconds["regular"] for record in records)  # the calls, which hold the push-outs
    assert sum(record.seconds["pushout"] for record in records) < whole < wall


def test_a_run_s_callback_sees_every_record_as_it_is_made_and_its_summary_is_the_work_s():
    """The callback gets every record; a completed run's summary has no message, and its seconds and counters
    are the work's."""
    seen = []
    sim = Simulation(*simulation2(7.0), SolverOptions(ds=0.05, T=2.0, keep_every=5))
    run = sim.run(callback=seen.append)
    assert [record.step for record in seen] == list(range(run.summary.steps + 1))
    assert all(any(kept is record for record in seen) for kept in run.records)
    assert run.summary.status == "completed" and run.summary.message == ""
    assert run.summary.seconds == sim.work.phase_seconds() and run.summary.counters == sim.work.counters()
    again = []
    steps = simulate(*simulation2(7.0), SolverOptions(ds=0.05, T=2.0), callback=again.append).summary.steps
    assert len(again) == steps + 1


def test_a_breakdown_ends_the_run_with_its_diagnosis_on_the_last_record():
    """(B), Remark 5: a straight tree stem grows into a disc head on.  The run ends ``breakdown`` after the
    step that met it, whose record is the last; the diagnosis says when (t, the record's), where (the node,
    its arc length s = t at the tip, its point on the record's polygon), the row norm (the rows vanish), the
    depth, and the message that the summary's says after the time."""
    scene = Scene(StraightStem(1.0, (0.0, 1.0)), obstacles=(Disc((0.0, 1.5), 0.4),))
    run = simulate(scene, Model(), SolverOptions(ds=0.05, T=2.0))
    summary, where, last = run.summary, run.summary.breakdown, run.records[-1]
    assert summary.status == "breakdown" and where["t"] == summary.t_end == last.t
    assert where["node"] == len(last.P) - 1 and where["s"] == pytest.approx(last.t)
    np.testing.assert_allclose(where["point"], last.P[where["node"]], rtol=0, atol=1e-15)
    assert where["row_norm"] < 1e-12 and where["depth"] == pytest.approx(0.05)  # the tip one ds into the disc
    assert summary.message == f"t = {where['t']:.6g}: {where['diagnostic']}" and "(B)" in where["diagnostic"]


def test_a_non_finite_tangent_fails_the_run_without_its_record():
    """A tangent made NaN after the third push-out (the state of step 3): the next step ends the run
    ``failed``, saying when, and the run yields the records before it only."""
    def poison(stem, made):
        if made == 3:
            stem.k = stem.k.copy()
            stem.k[4, 1] = np.nan

    sim = Simulation(*simulation2(7.0), SolverOptions(ds=0.05, T=2.0))
    sim.push_out, sim.steps_per_call = Watched(sim.push_out, after=poison), 1
    records = list(sim.steps())
    assert [record.step for record in records] == [0, 1, 2, 3]
    assert sim.summary.status == "failed" and sim.summary.steps == 4
    assert sim.summary.message == f"non-finite tangent at t = {sim.stem.t:.6g}"
