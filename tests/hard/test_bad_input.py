"""Bad input at the config and solver level: a one-line ConfigError naming the field.

Every case composes ``hard/breakdown`` (a tree stem of length 0.1, one disc) with
overrides and builds it as the app does; none may reach numpy or scipy and fail
there with a traceback of their own.
"""
from __future__ import annotations

import pytest

from stemsolver import ConfigError, simulate

from tests.hard.conftest import hard_case

CASES = {
    "negative radius": (["scene.obstacles.0.radius=-0.5"], "scene.obstacles[0].radius"),
    "zero radius": (["scene.obstacles.0.radius=0"], "scene.obstacles[0].radius"),
    "zero ds": (["solver.ds=0"], "solver.ds"),
    "negative ds": (["solver.ds=-0.01"], "solver.ds"),
    "dt > ds": (["solver.dt=0.02"], "solver.dt"),
    "zero dt": (["solver.dt=0"], "solver.dt"),
    "T = t0": (["solver.T=0.1"], "solver.T"),
    "T < t0": (["solver.T=0.05"], "solver.T"),
    "initial stem inside an obstacle": (["scene.obstacles.0.center=[0.0,0.05]", "scene.obstacles.0.radius=0.02"],
                                        "scene.obstacles[0]"),
    "obstacle containing the root": (["scene.obstacles.0.center=[0.0,0.0]"], "scene.obstacles[0]"),
    "root on the boundary": (["scene.obstacles.0.center=[0.0,-0.5]"], "scene.obstacles[0]"),
    "NaN ds": (["solver.ds=nan"], "solver.ds"),
    "NaN T": (["solver.T=nan"], "solver.T"),
    "infinite T": (["solver.T=inf"], "solver.T"),
    "NaN beta": (["model.beta=nan"], "model.beta"),
    "infinite kappa": (["model.kappa=inf"], "model.kappa"),
    "NaN centre": (["scene.obstacles.0.center=[nan,1.5]"], "scene.obstacles[0].center"),
    "NaN direction": (["scene.stem.direction=[nan,1.0]"], "scene.stem.direction"),
    "zero direction": (["scene.stem.direction=[0.0,0.0]"], "scene.stem.direction"),
    "NaN length": (["scene.stem.length=nan"], "scene.stem.length"),
    "unknown shape": (["scene.obstacles.0.shape=triangle"], "scene.obstacles[0].shape"),
    "unknown initial stem": (["scene.stem.shape=spiral"], "scene.stem.shape"),
    "unknown scheme": (["solver.scheme=rk4"], "solver.scheme"),
    "field of another shape": (["scene.obstacles.0.shape=box"], "scene.obstacles[0].radius"),
    "3D disc in a 2D scene": (["scene.obstacles.0.center=[0.0,1.5,0.0]"], "scene.obstacles[0]"),
    "flat box": (["scene.obstacles=[{shape:box,center:[0.5,1.5],half_size:[0.0,0.2]}]"],
                 "scene.obstacles[0].half_size[0]"),
    "negative gamma": (["model.clinging=true", "model.gamma=-1"], "model.gamma"),
    "zero delta0": (["model.clinging=true", "model.gamma=7", "model.delta0=0"], "model.delta0"),
    "NaN alpha": (["model.alpha=nan"], "model.alpha"),
    "zero push-out tolerance": (["solver.pushout_tol=0"], "solver.pushout_tol"),
    "no push-out round": (["solver.pushout_max_iter=0"], "solver.pushout_max_iter"),
    "negative breakdown rate": (["solver.breakdown_rate=-1"], "solver.breakdown_rate"),
    "NaN contact margin": (["solver.contact_margin=nan"], "solver.contact_margin"),
    # a grid too coarse for the scene, constants that overflow, a run too large (before the first step)
    "ds through the disc": (["solver.ds=10", "solver.T=200"], "solver.ds"),
    "ds = 1e300": (["solver.ds=1e300"], "solver.ds"),
    "ds beyond (T - t0) / 10": (["solver.ds=0.2", "solver.T=1"], "solver.ds"),
    "kappa = 1e300": (["model.kappa=1e300"], "model.kappa"),
    "beta = 1e6 overflows": (["model.beta=1e6"], "model.beta"),
    "1.9e7 steps": (["solver.dt=1e-7"], "solver.dt"),
    "ds = 1e-9": (["solver.ds=1e-9"], "solver.ds"),
    "gamma on a tree stem": (["model.gamma=5"], "model.gamma"),
    "delta0 on a tree stem": (["model.delta0=0.1"], "model.delta0"),
    "twist weight in the plane": (["model.c1=2"], "model.c1"),
    "a typo added with +": (["+model.gama=3"], "model.gama"),
    "a _target_ added with +": (["+scene._target_=os.system"], "scene._target_"),
    "a typo in an obstacle": (["+scene.obstacles.0.radus=1"], "scene.obstacles[0].radus"),
    "empty graph coefficients": (["scene.stem.shape=graph", "scene.stem.coefficients=[]"], "scene.stem.coefficients"),
    "three-value y_range": (["scene.stem.shape=graph", "scene.stem.y_range=[0,1,2]"], "scene.stem.y_range"),
    "capsule with a 2D a and a 3D b": (["scene.obstacles=[{shape:capsule,a:[0.5,1.5],b:[0.5,2.0,0.0],radius:0.2}]"],
                                       "scene.obstacles[0].b"),
}


@pytest.mark.parametrize("overrides, field", CASES.values(), ids=CASES.keys())
def test_one_line_error_naming_the_field(overrides, field):
    with pytest.raises(ConfigError) as error:
        simulate(*hard_case("breakdown", *overrides))
    assert error.value.field == field
    assert str(error.value).startswith(f"{field}: ") and "\n" not in str(error.value)


def test_the_size_limit_is_lifted_by_force():
    options = hard_case("breakdown", "solver.dt=1e-7", "solver.force=true")[2]
    assert options.force and options.size(0.1)[0] == 19_000_000  # (T - t0) / dt, checked by hand: (2 - 0.1) / 1e-7


def test_the_limits_are_stated_in_the_message():
    with pytest.raises(ConfigError, match=r"coarser than 0\.5 x the size of scene\.obstacles\[0\] = 0\.25; "
                                          r"give solver\.ds <= 0\.25"):
        simulate(*hard_case("breakdown", "solver.ds=0.3", "solver.T=20"))
