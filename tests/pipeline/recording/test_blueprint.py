"""The viewer shows the science first: the stem view takes most of the window, the energies and norms
beside it on the t timeline, the solver's diagnostics in a tab that is not open; the recording describes
its run and its stem view has a scale."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.recording.blueprint import SCIENCE, TABS, blueprint, scale_length
from pipeline.recording.replay import dataset
from pipeline.tables.metrics import METRICS, PLOT_ORDER, PLOTS

CONTACT = ("clinging", "contact", "gravity")


def layout(effects, dim):
    bp = blueprint(effects, dim, (np.zeros(dim), np.ones(dim)), {"energy": (0.0, 1.0)})
    stem_column, tabs = bp.root_container.contents
    return bp, stem_column, tabs


@pytest.mark.parametrize("dim", [2, 3])
def test_the_stem_view_has_most_of_the_window_and_mu_below_it(dim):
    bp, stem_column, tabs = layout(CONTACT, dim)
    shares = bp.root_container.column_shares
    assert shares[0] > shares[1]
    stem, mu = stem_column.contents
    assert stem.origin == "/" and mu.origin == "/mu"
    assert stem_column.row_shares[0] > stem_column.row_shares[1]


def test_the_energies_and_norms_are_the_open_tab_and_the_diagnostics_a_closed_one():
    _, _, tabs = layout(CONTACT, 2)
    assert [tab.name for tab in tabs.contents] == list(TABS) and tabs.active_tab == 0
    science, description, diagnostics = tabs.contents
    assert [view.origin for view in science.contents] == [f"/series/{plot}" for plot in PLOT_ORDER if plot in SCIENCE]
    assert {"/series/penetration", "/series/omega", "/series/mu_mass", "/series/energy"} <= {
        view.origin for view in science.contents}
    diagnostic = {metric.plot for metric in METRICS if metric.diagnostic}
    assert {view.origin for view in diagnostics.contents} == {f"/series/{plot}" for plot in diagnostic}
    assert {"/series/seconds", "/series/counts", "/series/nodes", "/series/k_drift", "/series/length"} == {
        view.origin for view in diagnostics.contents}
    assert description.origin == "/description"
    every_plot = {view.origin for tab in (science, diagnostics) for view in tab.contents}
    assert every_plot == {f"/series/{plot}" for plot in set(PLOTS.values())}  # every plot has a home


def test_the_plots_are_on_t_and_the_viewer_follows_to_the_final_state():
    bp, _, _ = layout(CONTACT, 2)
    assert bp.time_panel.timeline == "t" and bp.time_panel.play_state == "following"


def test_a_free_stem_has_no_contact_plots_and_no_mu_view():
    _, stem_column, tabs = layout(("gravity",), 2)
    assert len(stem_column.contents) == 1
    origins = {view.origin for tab in (tabs.contents[0], tabs.contents[2]) for view in tab.contents}
    assert not {"/series/penetration", "/series/omega", "/series/mu_mass", "/series/energy", "/series/counts"} & origins


def test_bare_hides_the_top_panel_for_pictures():
    assert blueprint(CONTACT, 2, bare=True).top_panel.state == "hidden"
    assert blueprint(CONTACT, 2).top_panel.state != "hidden"


@settings(max_examples=50, deadline=None)
@given(st.floats(1e-6, 1e6))
def test_the_scale_bar_has_a_round_length_of_a_fifth_to_a_twelfth_and_a_half_of_the_scene(size):
    length = scale_length(np.zeros(2), np.array([size, size / 3]))
    mantissa = length / 10 ** np.floor(np.log10(length))
    assert np.isclose(mantissa, 1) or np.isclose(mantissa, 2) or np.isclose(mantissa, 5)
    assert size / 12.5 - 1e-12 * size <= length <= size / 5 + 1e-12 * size  # 1, 2, 5: steps of at most 2.5


def static_cells(path, entity: str, column: str):
    with dataset(path) as data:
        table = data.filter_contents([entity]).reader(index=None).to_pandas()
    return table[column].dropna().tolist()


def test_the_recording_describes_its_experiment_parameters_status_and_outcome(contact_rrd, contact_run):
    (text,) = static_cells(contact_rrd, "/description", "/description:TextDocument:text")
    text = text[0]
    assert text.startswith("# two_obstacles")
    assert "`gamma` = 7.0" in text and "`ds` = 0.05" in text
    assert f"{contact_run.summary.status}" in text and f"{contact_run.summary.steps} steps" in text
    assert "**outcome**" in text and "winding" in text


def test_the_stem_view_has_a_labelled_scale_bar_below_the_stem(contact_rrd, contact_run):
    strips = static_cells(contact_rrd, "/world/scale", "/world/scale:LineStrips2D:strips")
    labels = static_cells(contact_rrd, "/world/scale", "/world/scale:LineStrips2D:labels")
    (bar,) = strips[-1]
    bar = np.stack(bar)
    length = float(labels[-1][0])
    assert np.isclose(np.linalg.norm(bar[1] - bar[0]), length, rtol=1e-6)
    lowest = min(float(r.P[:, 1].min()) for r in contact_run.records)
    assert bar[:, 1].max() < lowest  # below everything the stem reached
