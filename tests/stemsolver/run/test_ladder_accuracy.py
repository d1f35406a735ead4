"""The ladder against converged references (slow tier): the estimate at ds = 0.01 on the paper's cases and
the hard catalogue within a factor 2 of the true error, and the true error of a ladder's result at most
its tolerance on Simulations 1 and 2 and free growth.

The references are computed independently of the ladder: one ``midpoint`` run at a small ds and dt
(ds 0.0025, dt = ds / 4 for the estimates at ds 0.01: a sixteenth of their first-order error; the
accuracy study's reference, ds 0.000625, dt = ds / 8, for the tolerances)."""
from __future__ import annotations

import dataclasses
from functools import lru_cache

import pytest

from pipeline.config.build import build
from pipeline.config.compose import compose
from pipeline.config.schema import experiment_names
from stemsolver import ConfigError, run_ladder
from stemsolver.geometry.curves import curve_distance
from stemsolver import active_effects
from stemsolver.run.ladder import compare, estimate_orders, run_level

pytestmark = pytest.mark.slow

PAPER = {"simulation1_left": (), "simulation1_right": (), "free_stem": (),
         **{f"two_obstacles gamma={g}": ("model.gamma=" + g,) for g in ("3", "4", "7")}}
HARD = [name for name in experiment_names() if name.startswith("hard/")]
#: The hard cases without a final curve to judge at ds 0.04 ... 0.01: the push-out breaks down (B) before T
#: by design, or at the coarse levels (near_breakdown_1e-4 at ds 0.04).
BREAKING = ("hard/breakdown", "hard/near_breakdown_1e-4", "hard/near_breakdown_1e-6", "hard/tip_on_boundary")
#: The cases whose errors at ds 0.04, 0.02, 0.01 are not yet in the asymptotic range although their
#: differences look it: the square's corner (errors against the reference 6.4e-3, 7.9e-3, 8.7e-3, then 1.9e-3
#: at ds 0.005, dt = ds), where three levels give order 1.01 and an estimate a tenth of the error.
#: And the long vine (T 30), whose differences grow from ds 0.02 to 0.01 (order -0.19: the ladder refines),
#: where the estimate at order 1 is 2.4 x the error.
PRE_ASYMPTOTIC = {"hard/square": "the corner's errors at ds 0.04 ... 0.01 grow, then fall at ds 0.005",
                  "hard/long_cling": "the differences grow from ds 0.02 to 0.01: the estimate is 2.4 x the error"}


@lru_cache(maxsize=None)
def case(name: str):
    experiment, *_ = name.split()
    return build(compose([f"+experiment={experiment}", "recording=off", *PAPER.get(name, ())]))


@lru_cache(maxsize=None)
def reference(name: str, ds: float, m: int):
    scene, model, options = case(name)
    level = run_level(scene, model, dataclasses.replace(options, scheme="midpoint", ds=ds, dt=ds / m))
    assert level.status == "completed", level.status
    return level.P


def estimate_at(name: str, finest: float):
    scene, model, options = case(name)
    levels = []
    for ds in (4 * finest, 2 * finest, finest):
        level = run_level(scene, model, dataclasses.replace(options, ds=ds, dt=None))
        if level.status != "completed":
            return None
        levels.append(compare(levels[-1], level, estimate_orders(options.scheme, active_effects(scene, model)))
                      if levels else level)
    return levels[-1]


@pytest.mark.parametrize("name", [*PAPER, *(pytest.param(h, marks=pytest.mark.xfail(strict=True, reason=PRE_ASYMPTOTIC[h]))
                                            if h in PRE_ASYMPTOTIC else h for h in HARD if h not in BREAKING)])
def test_the_estimate_at_ds_0_01_is_within_a_factor_2_of_the_true_error(name):
    try:
        level = estimate_at(name, 0.01)
    except ConfigError as error:  # a coarse level the scene refuses (a small obstacle): the case at its own ds
        pytest.skip(str(error))
    assert level is not None, "a level did not complete"
    true = curve_distance(level.P, reference(name, 0.0025, 4))
    if true == 0:  # an exact solution (hard/grazing: a vertical stem that gravity does not bend)
        assert level.estimate == 0
    else:
        assert 0.5 <= level.estimate / true <= 2, (level.estimate, true, level.order)


@pytest.mark.parametrize("tolerance", [1e-2, 1e-3, 1e-4])
@pytest.mark.parametrize("name", ["simulation1_left", "two_obstacles gamma=7", "free_stem"])
def test_the_true_error_of_the_result_is_at_most_the_tolerance(name, tolerance):
    scene, model, options = case(name)
    ladder = run_ladder(scene, model, dataclasses.replace(options, tolerance=tolerance, scheme="auto"))
    assert ladder.status == "resolved", ladder.reason
    true = curve_distance(ladder.final.P, reference(name, 0.000625, 8))
    assert true <= tolerance, (true, ladder.final.estimate, ladder.scheme, ladder.dt_ratio, ladder.final.ds)
