"""The solver's notebook API: ``Run.frame()``, ``Run.curves()``, ``SolverOptions.keep_every`` and a
stop condition, each against a plain run of the same scene that keeps every record."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from stemsolver import ConfigError, SolverOptions, Status, simulate
from stemsolver.problem.paper import simulation2
from stemsolver.run.metrics import METRICS

OPTIONS = dict(ds=0.05, T=3.0, scheme="rotation")


def untimed(frame):
    return frame.drop(columns=frame.filter(like="seconds").columns)


@pytest.fixture(scope="module")
def every_step():
    scene, model = simulation2()
    return simulate(scene, model, SolverOptions(**OPTIONS))


def test_the_frame_holds_the_metrics_of_every_step(every_step):
    frame = every_step.frame()
    records = every_step.records
    assert list(frame.index) == [r.step for r in records] == list(range(every_step.summary.steps + 1))
    assert list(frame.columns) == ["t", *(m.name for m in METRICS if m.name in frame.columns)]
    for record in (records[0], records[len(records) // 2], records[-1]):
        row = {k: v for k, v in record.scalars().items() if k != "step"}
        assert frame.loc[record.step, list(row)].to_dict() == pytest.approx(row, nan_ok=True)
    assert frame["contacts"].max() > 0, "the scene reaches the discs: the frame covers steps with contact"


def test_keep_every_keeps_every_nth_record_and_the_last_and_the_metrics_of_all(every_step):
    scene, model = simulation2()
    sparse = simulate(scene, model, SolverOptions(**OPTIONS, keep_every=7))
    last = every_step.summary.steps
    kept = [r.step for r in sparse.records]
    assert kept == sorted({*range(0, last + 1, 7), last})
    for (t, P), record in zip(sparse.curves(), sparse.records):
        same = every_step.records[record.step]
        assert t == same.t and np.array_equal(P, same.P) and np.array_equal(record.mu, same.mu)
    assert untimed(sparse.frame()).equals(untimed(every_step.frame()))


def test_a_stop_condition_ends_the_run_at_the_first_record_it_holds_for(every_step):
    scene, model = simulation2()
    height = 1.6
    stopped = simulate(scene, model, SolverOptions(**OPTIONS), until=lambda record: record.tip[1] >= height)
    tips = [r.tip[1] for r in every_step.records]
    first = next(i for i, y in enumerate(tips) if y >= height)
    assert 0 < first < every_step.summary.steps
    assert stopped.summary.status is Status.STOPPED and f"t = {stopped.records[-1].t:.6g}" in stopped.summary.message
    assert [r.step for r in stopped.records] == list(range(first + 1)) and stopped.summary.steps == first
    assert np.array_equal(stopped.records[-1].P, every_step.records[first].P)


def test_keep_every_below_one_is_refused_naming_the_field():
    with pytest.raises(ConfigError, match=r"^solver\.keep_every: 0 < 1"):
        SolverOptions(keep_every=0).validate(0.1)


@pytest.mark.parametrize("tolerance, effects, clinging, field, problem, fix", [
    (1e-3, None, True, "solver.tolerance", "a Simulation runs one resolution",
     "run the ladder of resolutions: stemsolver.run_ladder"),
    (None, {"contact", "wind"}, True, "effects", "unknown effects ['wind']", "choose from "),
    (None, {"clinging"}, False, "effects", "asks for clinging but the model has none",
     "give model.clinging (gamma = 0 for zero strength)"),
], ids=["tolerance", "unknown effect", "clinging without a law"])
def test_a_simulation_refuses_what_it_cannot_run_naming_the_field_and_the_fix(tolerance, effects, clinging, field,
                                                                             problem, fix):
    from stemsolver import Simulation

    scene, model = simulation2()
    model = model if clinging else dataclasses.replace(model, clinging=None)
    with pytest.raises(ConfigError) as error:
        Simulation(scene, model, SolverOptions(ds=0.05, T=3.0, tolerance=tolerance), effects=effects)
    assert error.value.field == field and str(error.value).startswith(f"{field}: {problem}; {fix}")


def test_a_run_makes_its_steps_to_t_exactly_from_the_stem_s_birth_or_from_a_given_start():
    """A stem of length 1 (alpha infinite: born at t0 = 1) to T = 3 at dt = 0.05 makes (T - t0) / dt = 40
    steps, the last at T; from a given start at t = 2 it makes 20."""
    from stemsolver import Model, Scene, Simulation, StraightStem

    scene, options = Scene(StraightStem(1.0, (0.0, 1.0))), SolverOptions(ds=0.05, T=3.0)
    sim = Simulation(scene, Model(), options)
    records = list(sim.steps())
    assert sim.t0 == 1.0 and sim.n_steps == 40 == len(records) - 1 and records[-1].t == 3.0
    later = Simulation(scene, Model(), options)
    for _ in range(20):
        later.step()
    resumed = Simulation(scene, Model(), options, start=later.stem)
    assert resumed.t0 == pytest.approx(2.0, abs=1e-12) and resumed.n_steps == 20
    assert list(resumed.steps())[-1].t == 3.0


def test_a_simulation_of_every_effect_starts_from_the_scene_s_stem_on_its_grid():
    """Every effect may be asked for; the first state is the scene's initial stem discretised at ds with the
    model's alpha (elongation), and there is no summary before the run's end."""
    from stemsolver import Simulation
    from stemsolver.problem.model import EFFECTS

    scene, model = simulation2()
    model = dataclasses.replace(model, alpha=5.0)
    sim = Simulation(scene, model, SolverOptions(ds=0.05, T=3.0), effects=frozenset(EFFECTS))
    k, h = scene.stem.discretize(0.05, 5.0)
    np.testing.assert_array_equal(sim.stem.k, k)
    np.testing.assert_array_equal(sim.stem.h, h)
    assert sim.effects == set(EFFECTS) and sim.summary is None
