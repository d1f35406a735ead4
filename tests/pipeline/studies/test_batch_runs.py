"""pipeline.studies.batch: many cells in one process give the app's summaries; the paper's cases land in their outcomes."""
from __future__ import annotations

import pandas as pd
import pytest

from pipeline.run.experiment import run_experiment
from pipeline.studies.batch import cell_ids, cell_overrides, compose_base, config_digest, run_cells
from pipeline.tables.compare import ignored
from pipeline.studies.phase import MAPS
from pipeline.tables.io import read_json

S2 = ["+experiment=two_obstacles", "solver.ds=0.02"]


def cells(values, overrides=S2):
    """The cells of ``values``, their ids the digests of their configs."""
    return [{"id": i, "values": v} for i, v in zip(cell_ids(overrides, values), values)]


def test_a_batch_cell_has_the_summary_of_the_app_for_the_same_overrides(compose_experiment, tmp_path):
    values = {"model.gamma": 4.0, "model.beta": 1.5}
    [cell] = cells([values])
    assert run_cells(S2, [cell], tmp_path / "store") == 1
    batch = read_json(tmp_path / "store" / f"{cell['id']}.json")
    overrides = [*S2, *cell_overrides(values), "recording=off"]
    app = run_experiment(compose_experiment(overrides, tmp_path / "app"), [*S2, *cell_overrides(values)])
    assert batch["cell"] == batch["config_digest"] == cell["id"] and batch["cpu_seconds"] > 0
    store_fields = ("cell", "cpu_seconds", "config_digest", "entry_digest")
    assert {k: v for k, v in batch.items() if not ignored(k) and k not in store_fields} == \
           {k: v for k, v in app.items() if not ignored(k)}


def test_a_finished_cell_is_not_run_again(tmp_path):
    job = cells([{"model.gamma": 7.0}])
    entry = tmp_path / f"{job[0]['id']}.json"
    run_cells(S2, job, tmp_path)
    first = entry.stat().st_mtime_ns
    assert run_cells(S2, job, tmp_path) == 0
    assert entry.stat().st_mtime_ns == first
    assert [p.name for p in tmp_path.iterdir()] == [entry.name], "only the summary is kept"


def test_jobs_share_the_cells_between_them(tmp_path):
    short = [*S2, "solver.T=2"]
    job = cells([{"model.gamma": g} for g in (3.0, 4.0, 7.0)], short)
    assert [run_cells(short, job, tmp_path, part, 2) for part in (0, 1)] == [2, 1]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(f"{c['id']}.json" for c in job)


def test_the_papers_three_clinging_strengths_land_in_the_outcomes_the_readme_states(tmp_path):
    s2 = MAPS["gamma_delta0"]
    job = cells([{"model.gamma": g, "model.delta0": 0.05} for g in (7.0, 4.0, 3.0)])
    run_cells(S2, job, tmp_path)
    table = pd.DataFrame([read_json(tmp_path / f"{c['id']}.json") for c in job])
    assert list(s2.outcome(table)) == ["curls_0", "curls_1", "neither"]


@pytest.mark.parametrize(("cx", "outcome"), [(1.2, "right_ccw"), (1.25, "left_cw")])
def test_the_papers_simulation1_centres_pass_on_the_side_and_turn_the_readme_states(tmp_path, cx, outcome):
    s1 = MAPS["simulation1_centre"]
    s1_overrides = ["+experiment=simulation1_left", "solver.ds=0.01"]
    [cell] = cells([{"scene.obstacles.0.center.0": cx, "scene.obstacles.0.center.1": 1.5}], s1_overrides)
    run_cells(s1_overrides, [cell], tmp_path)
    assert s1.outcome(pd.DataFrame([read_json(tmp_path / f"{cell['id']}.json")])).iloc[0] == outcome


def test_a_cells_id_is_the_digest_of_the_config_hydra_composes_for_it():
    """The id from the composed base and the values set on it equals the digest of the config that
    Hydra composes with the values as overrides; the paper's line is one cell in both Simulation 2
    maps; any other value is another cell."""
    values = [{"model.gamma": 4.0, "model.delta0": 0.05}, {"model.gamma": 4.0, "model.delta0": 0.06}]
    composed = [config_digest(compose_base([*S2, *cell_overrides(v)]), {}) for v in values]
    assert cell_ids(S2, values) == composed and len(set(composed)) == 2
    assert cell_ids(S2, [{"model.gamma": 4.0, "model.beta": 2.0}]) == composed[:1], "the same composed config"
    s1 = ["+experiment=simulation1_left", "solver.ds=0.01"]
    centre = {"scene.obstacles.0.center.0": 1.25, "scene.obstacles.0.center.1": 1.5}
    assert cell_ids(s1, [centre]) == [config_digest(compose_base([*s1, *cell_overrides(centre)]), {})]
