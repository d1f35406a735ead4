"""The 3D experiments, built from their configs as ``python -m pipeline +experiment=NAME``
builds them: the vine twining around a branch (a helix about the branch axis), the
tree stem that a ball pushes out of its plane, and what the twist weight c1 of
(E33) changes."""
from __future__ import annotations

import numpy as np
import pytest

from stemsolver import Disc, Scene, simulate

from tests.stemsolver.spatial_scenes import axis_winding


def twist_share(run) -> float:
    """Share of sum |omega|^2 over all steps that is twist (along k), from the records."""
    twist = total = 0.0
    for record in run.records[1:]:
        k = np.diff(record.P, axis=0)
        k /= np.linalg.norm(k, axis=1, keepdims=True)
        twist += np.sum(np.sum(record.omega * k, axis=1) ** 2)
        total += np.sum(record.omega ** 2)
    return twist / total


def test_vine_twines_around_the_branch_as_a_helix(experiment):
    scene, model, options = experiment("vine_branch_3d", "solver.ds=0.02")
    run = simulate(scene, model, options)
    assert run.summary.status == "completed"
    branch = scene.obstacles[0]
    turns, advance = axis_winding(run.records[-1].P, branch, model.clinging.delta0)
    assert abs(turns) >= 1.0
    assert advance >= branch.radius  # not a ring: the coil climbs along the axis
    assert max(r.E_after for r in run.records) <= options.pushout_tol * options.ds ** 2
    assert run.records[-1].P[:, 2].min() >= 0.0  # never below the root, the ground being under it


def out_of_plane(scene: Scene, model, options) -> np.ndarray:
    run = simulate(scene, model, options)
    assert run.summary.status == "completed"
    return run.records[-1].P


def test_ball_off_the_plane_pushes_the_stem_out_of_it(experiment):
    """Off-plane ball: the stem leaves the plane (x, z) and its mirror image mirrors it; a ball
    centred in the plane keeps it there exactly (the symmetry y -> -y of the scene)."""
    scene, model, options = experiment("stem_ball_3d", "solver.ds=0.02")
    ball = scene.obstacles[0]
    P = out_of_plane(scene, model, options)
    assert np.abs(P[:, 1]).max() >= 0.2 * ball.radius
    assert np.sign(P[-1, 1]) == -np.sign(ball.center[1])  # pushed away from the ball's side
    x, y, z = ball.center
    mirrored = out_of_plane(Scene(scene.stem, (Disc((x, -y, z), ball.radius),)), model, options)
    np.testing.assert_allclose(mirrored, P * [1.0, -1.0, 1.0], atol=1e-12)
    planar = out_of_plane(Scene(scene.stem, (Disc((x, 0.0, z), ball.radius),)), model, options)
    assert np.abs(planar[:, 1]).max() == 0.0
    assert np.abs(planar - P).max() >= 0.2 * ball.radius


def test_twist_stiffness_moves_the_push_out_from_twisting_to_bending(experiment):
    """The sweep of ``twist_sweep``: as c1/c2 grows the twist share of omega falls to zero (nec3)
    and the deflected stem ends elsewhere, by far more than the discretisation error of its tip."""
    def grow(c1, ds=0.02):
        return simulate(*experiment("twist_sweep", f"solver.ds={ds}", f"model.c1={c1}"))

    runs = [grow(c1) for c1 in (0.01, 1.0, 100.0)]
    shares = [twist_share(run) for run in runs]
    tips = [run.records[-1].P[-1] for run in runs]
    assert shares[0] > 0.5 > shares[1] > shares[2]
    assert shares[2] <= 1e-3
    error = np.linalg.norm(grow(1.0, ds=0.01).records[-1].P[-1] - tips[1])
    assert np.linalg.norm(tips[0] - tips[2]) >= 10 * error


@pytest.mark.parametrize("name", ["vine_branch_3d", "stem_ball_3d"])
def test_the_3d_experiments_run_through_the_app(name, compose_experiment, tmp_path):
    """``python -m pipeline +experiment=NAME``'s code path: a 3D recording and summary with the tip in space."""
    from pipeline.run.experiment import run_experiment

    overrides = [f"+experiment={name}", "solver.ds=0.04", "recording.level=series"]
    row = run_experiment(compose_experiment(overrides, tmp_path), overrides, progress=False)
    from pipeline.recording.replay import metrics_table

    assert row["status"] == "completed"
    recorded = metrics_table(tmp_path / "recording.rrd")  # the recording holds every step of this run
    assert recorded["step"].tolist() == list(range(row["steps"] + 1))
    assert [recorded["tip_" + c].iloc[-1] for c in "xyz"] == [row["final_tip_" + c] for c in "xyz"]
    assert abs(row["final_tip_y"]) > row["solver.ds"]  # off the vertical plane (x, z) it started in


def test_twist_stiffness_sets_the_pitch_of_the_helix(experiment):
    """Around the branch, a stiffer twist (c1/c2 from 0.1 to 100) keeps the turns and stretches the coil
    along the axis: the push-out can no longer roll the vine about its tangent, it bends it along the branch."""
    coils = []
    for c1 in (0.1, 100.0):
        scene, model, options = experiment("vine_branch_3d", "solver.ds=0.02", f"model.c1={c1}")
        run = simulate(scene, model, options)
        assert run.summary.status == "completed"
        coils.append(axis_winding(run.records[-1].P, scene.obstacles[0], model.clinging.delta0))
    (turns_soft, advance_soft), (turns_stiff, advance_stiff) = coils
    assert min(abs(turns_soft), abs(turns_stiff)) >= 1.0
    assert advance_stiff / abs(turns_stiff) >= 2 * advance_soft / abs(turns_soft)


def test_the_turns_the_docs_quote_are_those_of_the_experiments_summary(experiment):
    """docs/3d.md quotes the vine's turns about the branch: they are ``winding_0`` of the summary of
    ``+experiment=vine_branch_3d`` at its own resolution, to the digits quoted."""
    import math
    import re
    from pathlib import Path

    from stemsolver.run.outcomes import outcome_measures

    page = (Path(__file__).resolve().parents[3] / "docs" / "3d.md").read_text()
    turns, radians = re.search(r"([\d.]+) turns about the branch axis at T = 5 \(`winding_0` = (-?[\d.]+) rad", page).groups()
    scene, model, options = experiment("vine_branch_3d")
    run = simulate(scene, model, options)
    winding = outcome_measures(run.records[-1].P, scene.obstacles, initial=run.records[0].P)["winding_0"]
    assert run.summary.status == "completed" and options.ds == 0.01 and options.T == 5.0
    assert f"{abs(winding) / (2 * math.pi):.2f}" == turns and f"{winding:.1f}" == radians
