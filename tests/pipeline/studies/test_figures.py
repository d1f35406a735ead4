"""The static figure of a planar run (``pipeline.figures.stem_figure``): what it draws is the run's."""
from __future__ import annotations

import matplotlib
import numpy as np
import pytest

from pipeline.figures import chosen_records, stem_figure
from stemsolver import SolverOptions, simulate
from stemsolver.problem.paper import simulation2

matplotlib.use("Agg")


@pytest.fixture(scope="module")
def vine():
    scene, model = simulation2()
    return scene, simulate(scene, model, SolverOptions(ds=0.05, T=4.0, scheme="rotation", keep_every=4))


def test_the_figure_draws_the_chosen_curves_the_contact_set_and_mu(vine, tmp_path):
    scene, run = vine
    fig = stem_figure(run, scene, times=(1.0, 2.5, 4.0), path=tmp_path / "vine")
    top, below = fig.axes
    chosen = chosen_records(run, (1.0, 2.5, 4.0))
    curves = [line.get_xydata() for line in top.get_lines()]
    assert len(curves) == len(chosen) == 3
    for xy, record in zip(curves, chosen):
        assert np.array_equal(xy, record.P)
    final = chosen[-1]
    assert final.t == 4.0 and len(final.chi) > 0, "the vine touches the disc at the end"
    contact = top.collections[-1].get_offsets()
    assert np.array_equal(np.asarray(contact), final.P[final.chi])
    masses = below.collections[0].get_segments()
    assert np.allclose([segment[1, 1] for segment in masses], final.mu)
    for suffix in (".png", ".pdf"):
        assert (tmp_path / f"vine{suffix}").stat().st_size > 1000


def test_the_chosen_records_are_the_kept_ones_nearest_to_the_times(vine):
    _, run = vine
    kept_times = np.array([r.t for r in run.records])
    for wanted in (0.3, 1.9, 3.99):
        (record,) = chosen_records(run, (wanted,))
        assert abs(record.t - wanted) == np.min(abs(kept_times - wanted))
    default = chosen_records(run, None)
    assert default[0] is run.records[0] and default[-1] is run.records[-1] and len(default) == 6
