"""Bad input is refused with a ConfigError whose one-line message names the field (issue 2, item 1)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from stemsolver import (Capsule, Clinging, ConfigError, CurveStem, Disc, HalfPlane, Model, Scene, Simulation,
                        SolverOptions, StraightStem)

UP = StraightStem(1.0, (0.0, 1.0))
DISC = Disc((0.8, 1.5), 0.5)
VINE = Model(beta=2.0, kappa=1.0, clinging=Clinging(7.0, 0.05))
OPTIONS = SolverOptions(ds=0.02, T=2.0)

CASES = {
    "zero radius": (Scene(UP, (Disc((0.8, 1.5), 0.0),)), VINE, OPTIONS, "scene.obstacles[0].radius"),
    "negative radius": (Scene(UP, (DISC, Disc((-0.8, 1.5), -0.5))), VINE, OPTIONS, "scene.obstacles[1].radius"),
    "negative capsule radius": (Scene(UP, (Capsule((0.5, 1.0), (1.0, 1.0), -0.1),)), VINE, OPTIONS,
                                "scene.obstacles[0].radius"),
    "disc through the root": (Scene(UP, (Disc((0.3, 0.0), 0.3),)), VINE, OPTIONS, "scene.obstacles[0]"),
    "root inside a disc": (Scene(UP, (Disc((0.1, 0.0), 0.3),)), VINE, OPTIONS, "scene.obstacles[0]"),
    "ground through the root": (Scene(UP, (HalfPlane((0.0, 0.0), (0.0, 1.0)),)), VINE, OPTIONS, "scene.obstacles[0]"),
    "initial stem enters a disc": (Scene(UP, (DISC, Disc((0.1, 0.8), 0.2))), VINE, OPTIONS, "scene.obstacles[1]"),
    "initial curve enters a disc": (Scene(CurveStem(lambda u: np.stack((1 - (u - 1) ** 2, u), axis=-1), 0.0, 1.0),
                                          (Disc((1.0, 0.8), 0.1),)), VINE, OPTIONS, "scene.obstacles[0]"),
    "non-finite centre": (Scene(UP, (Disc((math.nan, 1.5), 0.5),)), VINE, OPTIONS, "scene.obstacles[0].center"),
    "non-finite radius": (Scene(UP, (Disc((0.8, 1.5), math.inf),)), VINE, OPTIONS, "scene.obstacles[0].radius"),
    "non-finite stem length": (Scene(StraightStem(math.inf, (0.0, 1.0))), VINE, OPTIONS, "scene.stem.length"),
    "non-finite stem direction": (Scene(StraightStem(1.0, (math.nan, 1.0))), VINE, OPTIONS, "scene.stem.direction"),
    "non-finite curve": (Scene(CurveStem(lambda u: np.stack((np.where(u < 0.5, 0.0, np.nan), u), axis=-1),
                                         0.0, 1.0)), VINE, OPTIONS, "scene.stem"),
    "non-finite beta": (Scene(UP), Model(beta=math.nan), OPTIONS, "model.beta"),
    "non-finite kappa": (Scene(UP), Model(kappa=math.inf), OPTIONS, "model.kappa"),
    "non-finite gamma": (Scene(UP), Model(clinging=Clinging(math.inf, 0.05)), OPTIONS, "model.gamma"),
    "non-finite ds": (Scene(UP), VINE, SolverOptions(ds=math.nan), "solver.ds"),
    "non-finite T": (Scene(UP), VINE, SolverOptions(T=math.inf), "solver.T"),
    "zero ds": (Scene(UP), VINE, SolverOptions(ds=0.0), "solver.ds"),
    "negative ds": (Scene(UP), VINE, SolverOptions(ds=-0.01), "solver.ds"),
    "dt larger than ds": (Scene(UP), VINE, SolverOptions(ds=0.01, dt=0.02), "solver.dt"),
    "T at the initial length": (Scene(UP), VINE, SolverOptions(T=1.0), "solver.T"),
    "T before the initial length": (Scene(UP), VINE, SolverOptions(T=0.5), "solver.T"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_bad_input_raises_a_one_line_config_error_naming_the_field(case):
    scene, model, options, field = CASES[case]
    with pytest.raises(ConfigError) as error:
        Simulation(scene, model, options)
    message = str(error.value)
    assert error.value.field == field
    assert message.startswith(f"{field}: ")
    assert "\n" not in message and len(message) < 200


def test_the_valid_base_scene_is_accepted_as_given():
    """The cases above differ from this valid input in the one field they name: it builds a
    simulation of the scene as given, with the step count of its grid and every effect it calls for."""
    sim = Simulation(Scene(UP, (DISC,)), VINE, OPTIONS)
    assert sim.scene.obstacles == (DISC,) and sim.model == VINE
    assert sim.n_steps == round((OPTIONS.T - UP.length) / OPTIONS.ds)
    assert set(sim.effects) == {"gravity", "clinging", "contact"}
    edge = Simulation(Scene(UP), Model(), SolverOptions(ds=0.01, dt=0.01, T=1.01))
    assert edge.n_steps == 1 and set(edge.effects) == {"gravity"}
