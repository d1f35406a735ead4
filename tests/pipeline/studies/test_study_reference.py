"""The accuracy study's reference solution is converged: its self-estimate is below every error it judges."""
from __future__ import annotations

import numpy as np
import pytest

from pipeline.studies.accuracy import LADDER, SCENES, VARIANTS, study


def check_reference(scene: str) -> None:
    """Against every variant at the finest rung of the ladder, where the smallest errors are."""
    frame, refs, _ = study((scene,), LADDER[-1:], VARIANTS, repeats=1, log=lambda *_: None)
    ref = refs.iloc[0]
    assert ref.status == "completed" and (frame.status == "completed").all()
    for metric in ("tip", "curve"):
        assert ref[f"estimate_{metric}"] < frame[f"err_{metric}"].min()
    assert ref.converged


def test_free_growth_reference_is_converged():
    check_reference("free")


@pytest.mark.slow
@pytest.mark.parametrize("scene", [s for s in SCENES if s != "free"])
def test_reference_with_obstacles_is_converged(scene):
    check_reference(scene)


def test_orders_are_computed_between_successive_resolutions():
    """The table's order column against a hand computation: e = C h^p gives p exactly."""
    from pipeline.studies.accuracy import observed_order
    h = np.array(LADDER)
    assert np.allclose(observed_order(3.0 * h ** 1.5)[1:], 1.5)
    assert np.isnan(observed_order(h)[0])
