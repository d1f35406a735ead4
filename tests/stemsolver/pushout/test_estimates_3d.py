"""The paper's estimates on the 3D experiments at three resolutions (dt = ds = eps):
the penetration left after the push-out is O(eps^2) (ol3), ||omega_k||_Linf = O(eps)
(59) and mu_k([0, t_k]) = O(eps) (mubo), with constants that do not grow as eps
shrinks; the tangents stay unit vectors."""
from __future__ import annotations

import numpy as np
import pytest

from stemsolver import simulate

EXPERIMENTS = ("stem_ball_3d", "vine_branch_3d")


def scaled_maxima(experiment, name, ds):
    scene, model, options = experiment(name, f"solver.ds={ds}")
    run = simulate(scene, model, options)
    assert run.summary.status == "completed"
    steps = run.records[1:]
    assert max(r.k_drift for r in steps) <= 1e-12
    assert max(r.pushout_iterations for r in steps) > 0
    return (max(r.E_after for r in steps) / ds ** 2 / options.pushout_tol,
            max(r.omega_Linf for r in steps) / ds, max(r.mu_mass for r in steps) / ds)


def check_bounded(experiment, name, resolutions):
    table = np.array([scaled_maxima(experiment, name, ds) for ds in resolutions])
    assert np.all(table[:, 0] <= 1.0)  # E_after <= pushout_tol * ds^2 at every step
    for column in table[:, 1:].T:  # omega_Linf / ds and mu mass / ds: bounded, not growing
        assert column.max() <= 1.5 * column.min(), table


@pytest.mark.parametrize("name", EXPERIMENTS)
def test_estimates_hold_at_three_resolutions(experiment, name):
    check_bounded(experiment, name, (0.08, 0.04, 0.02))


@pytest.mark.slow
@pytest.mark.parametrize("name", EXPERIMENTS)
def test_estimates_hold_down_to_ds_0_005(experiment, name):
    check_bounded(experiment, name, (0.02, 0.01, 0.005))
