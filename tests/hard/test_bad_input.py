"""Bad input at the config and solver level: a one-line ConfigError naming the field.

Every case composes ``hard/breakdown`` (a tree stem of length 0.1, one disc) with
overrides and builds it as the app does; none may reach numpy or scipy and fail
there with a traceback of their own.
"""
from __future__ import annotations

import pytest
from conftest import hard_case

from stemsolver import ConfigError, simulate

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
    "negative gamma": (["model.clinging=true", "model.gamma=-1"], "model.clinging.gamma"),
    "zero delta0": (["model.clinging=true", "model.gamma=7", "model.delta0=0"], "model.clinging.delta0"),
    "NaN alpha": (["model.alpha=nan"], "model.alpha"),
    "zero push-out tolerance": (["solver.pushout_tol=0"], "solver.pushout_tol"),
    "no push-out round": (["solver.pushout_max_iter=0"], "solver.pushout_max_iter"),
    "negative breakdown rate": (["solver.breakdown_rate=-1"], "solver.breakdown_rate"),
    "NaN contact margin": (["solver.contact_margin=nan"], "solver.contact_margin"),
}


@pytest.mark.parametrize("overrides, field", CASES.values(), ids=CASES.keys())
def test_one_line_error_naming_the_field(overrides, field):
    with pytest.raises(ConfigError) as error:
        simulate(*hard_case("breakdown", *overrides))
    assert error.value.field == field
    assert str(error.value).startswith(f"{field}: ") and "\n" not in str(error.value)
