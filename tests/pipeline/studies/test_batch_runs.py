"""pipeline.studies.batch: many cells in one process give the app's summaries; the paper's cases land in their outcomes."""
from __future__ import annotations

import pandas as pd
import pytest

from pipeline.run.experiment import run_experiment
from pipeline.studies.batch import cell_overrides, run_cells
from pipeline.tables.compare import ignored
from pipeline.studies.phase import MAPS
from pipeline.tables.io import read_json

S2 = ["+experiment=two_obstacles", "solver.ds=0.02"]


def cells(values):
    return [{"id": f"c{i}", "values": v} for i, v in enumerate(values)]


def test_a_batch_cell_has_the_summary_of_the_app_for_the_same_overrides(compose_experiment, tmp_path):
    values = {"model.gamma": 4.0, "model.beta": 1.5}
    assert run_cells(S2, cells([values]), tmp_path / "store") == 1
    batch = read_json(tmp_path / "store" / "c0.json")
    overrides = [*S2, *cell_overrides(values), "recording=off"]
    app = run_experiment(compose_experiment(overrides, tmp_path / "app"), [*S2, *cell_overrides(values)])
    assert batch["cell"] == "c0" and batch["cpu_seconds"] > 0
    assert {k: v for k, v in batch.items() if not ignored(k) and k not in ("cell", "cpu_seconds")} == \
           {k: v for k, v in app.items() if not ignored(k)}


def test_a_finished_cell_is_not_run_again(tmp_path):
    job = cells([{"model.gamma": 7.0}])
    run_cells(S2, job, tmp_path)
    first = (tmp_path / "c0.json").stat().st_mtime_ns
    assert run_cells(S2, job, tmp_path) == 0
    assert (tmp_path / "c0.json").stat().st_mtime_ns == first
    assert [p.name for p in tmp_path.iterdir()] == ["c0.json"], "only the summary is kept"


def test_jobs_share_the_cells_between_them(tmp_path):
    job = cells([{"model.gamma": g} for g in (3.0, 4.0, 7.0)])
    assert [run_cells([*S2, "solver.T=2"], job, tmp_path, part, 2) for part in (0, 1)] == [2, 1]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c0.json", "c1.json", "c2.json"]


def test_the_papers_three_clinging_strengths_land_in_the_outcomes_the_readme_states(tmp_path):
    s2 = MAPS["gamma_delta0"]
    job = cells([{"model.gamma": g, "model.delta0": 0.05} for g in (7.0, 4.0, 3.0)])
    run_cells(S2, job, tmp_path)
    table = pd.DataFrame([read_json(tmp_path / f"c{i}.json") for i in range(3)])
    assert list(s2.outcome(table)) == ["curls_0", "curls_1", "neither"]


@pytest.mark.parametrize(("cx", "outcome"), [(1.2, "right_ccw"), (1.25, "left_cw")])
def test_the_papers_simulation1_centres_pass_on_the_side_and_turn_the_readme_states(tmp_path, cx, outcome):
    s1 = MAPS["simulation1_centre"]
    run_cells(["+experiment=simulation1_left", "solver.ds=0.01"],
              cells([{"scene.obstacles.0.center.0": cx, "scene.obstacles.0.center.1": 1.5}]), tmp_path)
    assert s1.outcome(pd.DataFrame([read_json(tmp_path / "c0.json")])).iloc[0] == outcome
