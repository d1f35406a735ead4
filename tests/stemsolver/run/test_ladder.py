"""The ladder of resolutions (stemsolver.run.ladder): the observed order and Richardson estimate, the
verdicts, the refusals, and the estimate of every scheme against a converged reference run."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from stemsolver import ConfigError, Model, Scene, Simulation, SolverOptions, StraightStem
from stemsolver.geometry.curves import curve_distance
from stemsolver.problem.model import SCHEMES
from stemsolver.problem.paper import simulation1
from stemsolver import active_effects
from stemsolver.run.ladder import (FIRST_LEVELS, MAX_LEVELS, ORDER_LOW, Costs, Ladder, Level, compare,
                                   estimate_orders, loglog, observed_order, richardson, run_level, study_scene)

FREE = Scene(StraightStem(0.5, (math.sqrt(0.5), math.sqrt(0.5))))
TREE = Model(beta=0.5, kappa=1.0)
FREE_T = 3.0


def arc(n: int = 200) -> np.ndarray:
    """A curved polygon of unit arc length per 1/n segment."""
    angle = np.linspace(0, 1.5, n)
    return np.vstack([[0.0, 0.0], np.cumsum(np.column_stack([np.cos(angle), np.sin(angle)]) / n, axis=0)])


def level(ds: float, P: np.ndarray, outcome: tuple = ()) -> Level:
    return Level(ds, ds, "completed", 100, 0.0, P, outcome)


def feed(ladder: Ladder, error: callable, outcome=lambda j: ()) -> list[Level]:
    """Levels whose final curves are the exact one translated by ``error(ds)``: their true errors."""
    exact = arc()
    while (options := ladder.next_options()) is not None:
        j = len(ladder.levels)
        ladder.add(level(options.ds, exact + [error(options.ds), 0.0], outcome(j)))
    return ladder.levels


def free_ladder(tolerance: float, scheme: str = "midpoint") -> Ladder:
    return Ladder(FREE, TREE, SolverOptions(T=FREE_T, tolerance=tolerance, scheme=scheme))


@pytest.mark.parametrize("scheme, p", [("midpoint", 2.0), ("strang", 2.0), ("rotation", 1.0), ("euler", 1.0)])
def test_the_estimate_of_an_error_c_ds_to_the_p_is_that_error(scheme, p):
    """Levels with the error 3 ds^p at the scheme's order: the observed order is p and the estimate of every
    level is its error."""
    levels = feed(free_ladder(1e-9 if p == 2 else 1e-4, scheme), lambda ds: 3 * ds ** p)
    for lv in levels[2:]:
        assert lv.order == pytest.approx(p, rel=1e-6)  # the translations are rounded at 1e-16 in P
        assert lv.estimate == pytest.approx(3 * lv.ds ** p, rel=1e-6)


def test_the_ladder_stops_at_the_first_level_whose_estimate_meets_the_tolerance():
    ladder = free_ladder(1e-4)
    levels = feed(ladder, lambda ds: 2 * ds ** 2)
    estimates = [lv.estimate for lv in levels]
    assert ladder.status == "resolved" and estimates[-1] <= 1e-4
    assert len(levels) == FIRST_LEVELS or estimates[-2] > 1e-4


@pytest.mark.parametrize("factor, ratios", [(10.0, [2.0, 2.0]), (1.2, [1.5]), (2.0, [(2.0 / 0.6) ** 0.5]),
                                           (3.0, [2.0])])
def test_an_estimate_above_the_tolerance_refines_to_the_ds_its_model_predicts(factor, ratios):
    """The planned finest level's error is ``factor`` x the tolerance (error C ds^2): the next level is at the ds
    where C ds^2 = 0.6 x the tolerance, its ratio kept within [1.5, 2], until the estimate meets the tolerance;
    its observed order, from unequal ratios, is still 2 and its estimate its error."""
    ladder = free_ladder(1e-3)
    finest = ladder.level_options(FIRST_LEVELS - 1).ds
    C = 1e-3 / finest ** 2 * factor
    levels = feed(ladder, lambda ds: C * ds ** 2)
    assert ladder.status == "resolved" and len(levels) == FIRST_LEVELS + len(ratios)
    assert [lv.ratio for lv in levels[FIRST_LEVELS:]] == pytest.approx(ratios, rel=1e-9)
    for lv in levels[2:]:
        assert lv.order == pytest.approx(2.0, rel=1e-6) and lv.estimate == pytest.approx(C * lv.ds ** 2, rel=1e-6)
    assert levels[-1].estimate <= 1e-3 < levels[-2].estimate


@pytest.mark.parametrize("p", [0.5, 1.0, 1.5, 2.0, 3.0])
@pytest.mark.parametrize("r_coarse, r_fine", [(2.0, 2.0), (2.0, 1.5), (4.0, 2.0), (1.5, 4.0)])
def test_the_observed_order_of_unequal_ratios_is_that_of_errors_c_ds_to_the_p(p, r_coarse, r_fine):
    ds = np.array([1.0, 1.0 / r_coarse, 1.0 / (r_coarse * r_fine)]) * 0.04
    e = 3.0 * ds ** p
    order = observed_order(e[0] - e[1], e[1] - e[2], r_coarse, r_fine)
    assert order == pytest.approx(p, rel=1e-9)
    assert richardson(e[1] - e[2], order, r_fine) == pytest.approx(e[2], rel=1e-9)


def test_an_order_the_scheme_cannot_give_is_unresolved_after_the_limit_of_levels():
    ladder = free_ladder(1e-2)
    levels = feed(ladder, lambda ds: ds ** 4)  # midpoint on free growth gives at most 2 (+ slack 1)
    assert ladder.status == "unresolved" and len(levels) == MAX_LEVELS
    assert "observed order 4.00 outside" in ladder.reason


def test_an_order_below_the_range_is_unresolved():
    ladder = free_ladder(1e-2)
    feed(ladder, lambda ds: ds ** (ORDER_LOW / 2))
    assert ladder.status == "unresolved" and "observed order 0.25 outside" in ladder.reason


def test_an_outcome_that_changes_between_levels_is_not_resolved_until_it_stays():
    ladder = free_ladder(1e-2)
    levels = feed(ladder, lambda ds: ds ** 2, outcome=lambda j: (("clings_0", j >= 2),))
    assert ladder.status == "resolved" and len(levels) == FIRST_LEVELS + 2  # levels 2, 3, 4 agree


def test_a_level_that_does_not_complete_leaves_the_ladder_unresolved():
    ladder = free_ladder(1e-2)
    for j in range(FIRST_LEVELS):
        options = ladder.next_options()
        status = "breakdown" if j == FIRST_LEVELS - 1 else "completed"
        ladder.add(dataclasses.replace(level(options.ds, arc()), status=status))
    assert ladder.status == "unresolved" and "breakdown" in ladder.reason


@pytest.mark.parametrize("tolerance", [0.0, -1e-3, math.nan, math.inf])
def test_a_tolerance_that_is_not_a_positive_number_is_refused(tolerance):
    with pytest.raises(ConfigError, match=r"^solver\.tolerance: .* must be a number > 0; "):
        SolverOptions(tolerance=tolerance).validate(0.5)


def test_a_tolerance_past_the_step_limit_is_refused_naming_the_limit():
    with pytest.raises(ConfigError, match=r"^solver\.tolerance: 1e-13 needs ds = .*\(limit .*\); give a larger "
                                          r"tolerance, or solver.force=true"):
        free_ladder(1e-13)


def test_auto_needs_a_tolerance_and_a_simulation_runs_one_resolution():
    with pytest.raises(ConfigError, match=r"^solver\.scheme: auto chooses by the tolerance"):
        SolverOptions(scheme="auto").validate(0.5)
    with pytest.raises(ConfigError, match=r"^solver\.tolerance: a Simulation runs one resolution"):
        Simulation(FREE, TREE, SolverOptions(T=FREE_T, tolerance=1e-3))


def test_the_study_scene_has_the_runs_contact_and_clinging_and_the_nearest_final_time():
    costs = Costs.load()
    scenes = costs.scenes()
    for effects in (frozenset(), frozenset({"contact"}), frozenset({"contact", "clinging"})):
        name = study_scene(costs, effects, 9.0)
        assert scenes[name][1:] == ("contact" in effects, "clinging" in effects)
        same = [t for t, *kind in scenes.values() if tuple(kind) == scenes[name][1:]]
        assert abs(scenes[name][0] - 9.0) == min(abs(t - 9.0) for t in same)


def test_auto_takes_the_variant_of_least_predicted_cost():
    ladder = free_ladder(1e-4, "auto")
    for scheme in SCHEMES:
        fixed = free_ladder(1e-4, scheme)
        assert ladder.prediction.cpu_s <= fixed.prediction.cpu_s


def test_the_longest_ladder_adds_the_predicted_cost_of_its_finer_levels():
    """cpu_s_longest: the planned levels (4 h, 2 h, h) and the MAX_LEVELS - FIRST_LEVELS finer ones a ladder may
    add (h / 2, h / 4), each at the study's CPU seconds interpolated in log-log, as the planned ones are."""
    ladder = free_ladder(1e-4)
    prediction, costs = ladder.prediction, ladder.costs
    ds, cpu, _ = costs.line(ladder.study, prediction.scheme, prediction.dt_ratio)
    added = prediction.ds * 2.0 ** -np.arange(1, MAX_LEVELS - FIRST_LEVELS + 1)
    assert prediction.cpu_s_longest == pytest.approx(prediction.cpu_s + loglog(added, ds, cpu, -3.0, -1.0).sum())
    assert prediction.cpu_s_longest > 4 * prediction.cpu_s, "the finer levels cost more than the planned"


def three_levels(scene, model, options, finest: float) -> list[Level]:
    levels = []
    for ds in (4 * finest, 2 * finest, finest):
        lv = run_level(scene, model, dataclasses.replace(options, ds=ds, dt=ds))
        levels.append(compare(levels[-1], lv, estimate_orders(options.scheme, active_effects(scene, model))) if levels else lv)
    return levels


@pytest.fixture(scope="module")
def free_reference():
    """Free growth by a much finer midpoint run (ds 0.000625, dt = ds / 2)."""
    return run_level(FREE, TREE, SolverOptions(ds=0.000625, dt=0.0003125, T=FREE_T)).P


@pytest.mark.parametrize("scheme", SCHEMES)
def test_the_estimate_of_each_scheme_on_free_growth_is_within_a_factor_2_of_its_true_error(scheme, free_reference):
    levels = three_levels(FREE, TREE, SolverOptions(T=FREE_T, scheme=scheme), 0.01)
    true = curve_distance(levels[-1].P, free_reference)
    assert 0.5 <= levels[-1].estimate / true <= 2, (levels[-1].estimate, true)


@pytest.fixture(scope="module")
def simulation1_reference():
    scene, model = simulation1()
    return run_level(scene, model, SolverOptions(ds=0.000625, dt=0.0003125, T=4.0)).P


@pytest.mark.slow
@pytest.mark.parametrize("scheme", SCHEMES)
def test_the_estimate_of_each_scheme_with_contact_is_within_a_factor_2_of_its_true_error(scheme, simulation1_reference):
    scene, model = simulation1()
    levels = three_levels(scene, model, SolverOptions(T=4.0, scheme=scheme), 0.01)
    true = curve_distance(levels[-1].P, simulation1_reference)
    assert 0.5 <= levels[-1].estimate / true <= 2, (levels[-1].estimate, true)


def test_an_observed_order_above_the_schemes_is_estimated_at_the_schemes():
    """Differences shrinking as ds^2.5 under a second-order scheme: the estimate takes order 2, above the error."""
    levels = feed(free_ladder(1e-9), lambda ds: 3 * ds ** 2.5)
    last = levels[-1]
    assert last.order == pytest.approx(2.5, rel=1e-6)
    assert last.estimate == pytest.approx(last.difference / (last.ratio ** 2 - 1), rel=1e-12)
    assert last.estimate > 3 * last.ds ** 2.5


def test_an_observed_order_below_the_schemes_is_estimated_at_the_schemes():
    """Differences shrinking as ds^0.75 under a first-order scheme on free growth: the estimate takes order 1."""
    levels = feed(free_ladder(1e-2, "rotation"), lambda ds: 3 * ds ** 0.75)
    last = levels[-1]
    assert last.order == pytest.approx(0.75, rel=1e-6)
    assert last.estimate == pytest.approx(last.difference / (last.ratio - 1), rel=1e-12)


def test_levels_that_agree_exactly_are_resolved_with_the_estimate_0():
    ladder = free_ladder(1e-3)
    levels = feed(ladder, lambda ds: 0.0)
    assert ladder.status == "resolved" and len(levels) == FIRST_LEVELS and levels[-1].estimate == 0
