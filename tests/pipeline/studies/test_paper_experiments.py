"""The app's experiments of the paper's simulations are the scenes of ``stemsolver.problem.paper``: the
same obstacles, the same model and the same initial stem on the grid (the YAML gives Simulation 1's
parabola as the graph x = 2y - y^2, whose tangents on the arc-length grid agree to the quadrature
of its re-parameterisation, 1e-10)."""
from __future__ import annotations

import numpy as np
import pytest

from pipeline.config.build import build
from pipeline.studies.reference import compose_config
from stemsolver.problem.paper import SIM1_LEFT, SIM1_RIGHT, simulation1, simulation2

EXPERIMENTS = {
    "simulation1_left": simulation1(SIM1_LEFT),
    "simulation1_right": simulation1(SIM1_RIGHT),
    "two_obstacles": simulation2(),
}


@pytest.mark.parametrize("name", EXPERIMENTS)
def test_the_experiment_is_the_paper_scene(name, tmp_path):
    scene, model, _ = build(compose_config([f"+experiment={name}", "recording=off"], tmp_path))
    paper_scene, paper_model = EXPERIMENTS[name]
    assert model == paper_model
    assert scene.obstacles == paper_scene.obstacles
    for ds in (0.05, 0.01):
        k, h = scene.stem.discretize(ds, model.alpha)
        paper_k, paper_h = paper_scene.stem.discretize(ds, model.alpha)
        np.testing.assert_allclose(h, paper_h, rtol=0, atol=1e-12)
        np.testing.assert_allclose(k, paper_k, rtol=0, atol=1e-9)
