"""Growth without obstacles: the response to gravity (F1), kappa (k x e3) in (PSD).

A vertical stem feels no torque (k x e3 = 0) and stays vertical; a tilted one
is rotated towards e3 at every step, and the mirror image of the initial stem
grows into the mirror image of the stem.
"""
from __future__ import annotations

import numpy as np
import pytest

from stemsolver import Clinging, Model, Scene, SolverOptions, StraightStem, simulate

OPTIONS = SolverOptions(ds=0.02, T=3.0)


@pytest.mark.parametrize("up", [(0.0, 1.0), (0.0, 0.0, 1.0)], ids=["2d", "3d"])
@pytest.mark.parametrize("model", [Model(beta=0.5, kappa=1.0),
                                   Model(beta=2.0, kappa=1.0, clinging=Clinging(7.0, 0.05))], ids=["tree", "vine"])
def test_a_vertical_stem_stays_vertical(up, model):
    run = simulate(Scene(StraightStem(0.3, up)), model, OPTIONS)
    assert run.summary.status == "completed"
    for rec in run.records:
        assert np.abs(rec.P[:, :-1]).max() < 1e-14
        np.testing.assert_allclose(rec.P[:, -1], np.linspace(0.0, rec.t, len(rec.P)), atol=1e-12)


def tilt_from_vertical(P: np.ndarray) -> np.ndarray:
    """Signed angle from e3 to each segment of P, positive towards +x."""
    k = np.diff(P, axis=0)
    return np.arctan2(k[:, 0], k[:, -1])


@pytest.mark.parametrize("direction", [(1.0, 1.0), (1.0, 0.0, 1.0)], ids=["2d", "3d"])
def test_a_tilted_stem_bends_upward(direction):
    """The tip turns towards e3 at every step until it is vertical; every segment ends up lifted.

    Afterwards the tip overshoots slightly: the older part below, still tilted, keeps
    turning everything above it (the integral in (41) runs from the root).
    """
    run = simulate(Scene(StraightStem(0.3, direction)), Model(beta=0.5, kappa=1.0), OPTIONS)
    tip = np.array([tilt_from_vertical(rec.P)[-1] for rec in run.records])
    upright = int(np.argmax(tip <= 0))
    assert upright > 0, "the tip reaches the vertical before T"
    assert np.all(np.diff(tip[:upright + 1]) < 0)
    final = tilt_from_vertical(run.records[-1].P)
    assert np.abs(final).max() < tip[0], "every segment is less tilted than the initial stem"


def test_mirrored_stems_grow_mirrored():
    model = Model(beta=0.5, kappa=1.0)
    right = simulate(Scene(StraightStem(0.3, (1.0, 1.0))), model, OPTIONS).records[-1].P
    left = simulate(Scene(StraightStem(0.3, (-1.0, 1.0))), model, OPTIONS).records[-1].P
    np.testing.assert_allclose(left, right * np.array([-1.0, 1.0]), atol=1e-12)
