"""The window edges of the phase maps: the bisection against an outcome with known steps, and the
committed edges of the paper's line against direct runs on either side of each edge."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pipeline.studies.batch import cell_ids, run_cells
from pipeline.studies.phase import MAPS, Axis, PhaseMap, bisect_edges
from pipeline.tables.io import read_json, read_table

WINDOWS = read_table(Path(__file__).parents[3] / "benchmarks" / "phase" / "windows.csv")


def stepped(steps: list[tuple[float, str]], first: str):
    """An outcome of x that is ``first`` below the first step and each step's label from it on."""
    def outcome(table: pd.DataFrame) -> pd.Series:
        labels = [first] + [label for _, label in steps]
        return pd.Series([labels[int(np.searchsorted([x for x, _ in steps], v, side="right"))] for v in table.x],
                         index=table.index)
    return outcome


def bisect(steps, first, width, n=11):
    """Bisect the edges of a row of ``n`` grid points on [0, 1] with the outcome ``stepped(steps, first)`` to
    ``width`` (``--edge-width``)."""
    phase_map = PhaseMap("synthetic", (), (Axis("x", 0.0, 1.0, n), Axis("y", 0.5, 0.5, 1)), (),
                         stepped(steps, first), line=0.5)
    row = pd.DataFrame({"x": phase_map.axes[0].values(), "y": 0.5})
    row["outcome"] = phase_map.outcome(row)
    calls = []

    def run(overrides, values, label):
        calls.append(values[0]["x"])
        return pd.DataFrame({"x": [values[0]["x"]]})

    return bisect_edges(phase_map, row.sample(frac=1.0, random_state=0), run, [], width), calls


@pytest.mark.parametrize("width", [0.01, 0.001])
def test_each_edge_is_bracketed_to_the_edge_width_around_the_known_step(width):
    steps = [(0.3337, "b"), (0.7071, "a")]
    edges, calls = bisect(steps, "a", width)
    assert [(e["below"], e["above"]) for e in edges] == [("a", "b"), ("b", "a")]
    for edge, (step, _) in zip(edges, steps):
        assert edge["lo"] < step <= edge["hi"], edge
        assert edge["hi"] - edge["lo"] <= width * (1 + 1e-9)
        assert edge["edge"] == pytest.approx(0.5 * (edge["lo"] + edge["hi"]))
        assert abs(edge["edge"] - step) <= width / 2
    grid_step = 0.1
    assert len(calls) == 2 * int(np.ceil(np.log2(grid_step / width) - 1e-9)), "halving, one run per halving"


def test_a_step_on_a_grid_point_and_a_third_outcome_inside_a_bracket():
    """A step at a grid value is bracketed from below; a narrow window of a third outcome between two
    grid points is followed on the side it replaces."""
    edges, _ = bisect([(0.4, "b")], "a", 0.01)
    assert len(edges) == 1 and edges[0]["lo"] < 0.4 <= edges[0]["hi"]
    edges, _ = bisect([(0.62, "c"), (0.66, "b")], "a", 0.005)
    [edge] = edges  # the grid sees a -> b between 0.6 and 0.7
    assert (edge["below"], edge["above"]) == ("a", "c") and edge["lo"] < 0.62 <= edge["hi"]


def paper_line_runs():
    """Each committed edge of the paper's line as (map, ds, gamma below, outcome, gamma above, outcome)."""
    rows = WINDOWS.drop_duplicates(["ds", "lo", "hi", "below", "above"])  # both maps share the line
    return [pytest.param(r.map, r.ds, r.lo, r.below, r.hi, r.above, id=f"ds{r.ds:g}-{r.below}-{r.above}-{r.edge:.3f}")
            for r in rows.itertuples()]


@pytest.mark.slow
@pytest.mark.parametrize(("name", "ds", "lo", "below", "hi", "above"), paper_line_runs())
def test_a_committed_edge_separates_direct_runs_on_either_side(tmp_path, name, ds, lo, below, hi, above):
    phase_map = MAPS[name]
    kx, ky = (a.key for a in phase_map.axes)
    overrides = [*phase_map.overrides, f"solver.ds={ds!r}"]
    values = [{kx: float(lo), ky: phase_map.line}, {kx: float(hi), ky: phase_map.line}]
    cells = [{"id": i, "values": v} for i, v in zip(cell_ids(overrides, values), values)]
    run_cells(overrides, cells, tmp_path)
    table = pd.DataFrame([read_json(tmp_path / f"{c['id']}.json") for c in cells])
    assert list(phase_map.outcome(table)) == [below, above]
