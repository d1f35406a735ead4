"""One solver, not two: a planar scene run in 2D and, lifted to the vertical plane
(x, z), in 3D gives the same curve, contact set and measure to rounding.

The 2D model is the planar case of the 3D code: a rotation vector w of the plane
is the vector (0, -w, 0) of space (counter-clockwise in (x, y) is about -e_y in
(x, z)); gravity kappa (k x e3), clinging grad psi x k and the push-out rows
(P_j - M_l) x n_j all lie along e_y, and omega has no twist part, so c1 plays
no role and W = c2 (E33).
"""
from __future__ import annotations

import numpy as np
import pytest

from stemsolver import Clinging, Model, SolverOptions, simulate
from stemsolver.problem.model import SCHEMES
from stemsolver.problem.paper import simulation2

from tests.stemsolver.spatial_scenes import lift_scene

TOL = 1e-10


def assert_same_run(run2, run3):
    assert run2.summary.status == run3.summary.status
    assert len(run2.records) == len(run3.records)
    for r2, r3 in zip(run2.records, run3.records):
        assert np.abs(r3.P[:, [0, 2]] - r2.P).max() <= TOL
        assert np.abs(r3.P[:, 1]).max() == 0.0
        np.testing.assert_array_equal(r3.chi, r2.chi)
        np.testing.assert_allclose(r3.mu, r2.mu, rtol=1e-8, atol=TOL)
        np.testing.assert_allclose(r3.omega[:, 1], -r2.omega, atol=TOL)
        assert np.abs(r3.omega[:, [0, 2]]).max(initial=0.0) <= TOL
        assert abs(r3.E_after - r2.E_after) <= TOL


@pytest.mark.parametrize("scheme", SCHEMES)
def test_vine_with_two_discs_is_the_same_curve_in_2d_and_3d(scheme):
    model = Model(beta=2, kappa=1, clinging=Clinging(7, 0.05), c1=3.0, c2=0.5)
    options = SolverOptions(ds=0.04, T=8, scheme=scheme)
    scene = simulation2()[0]
    assert_same_run(simulate(scene, model, options), simulate(lift_scene(scene), model, options))


def test_tree_stem_of_simulation_1_with_elongation_is_the_same_curve(experiment):
    scene, model, options = experiment("simulation1_right", "solver.ds=0.02", "model.alpha=2.0")
    assert np.isfinite(model.alpha)
    assert_same_run(simulate(scene, model, options), simulate(lift_scene(scene), model, options))
