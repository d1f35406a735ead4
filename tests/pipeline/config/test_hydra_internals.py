"""What the product takes from Hydra's private API (``pipeline.config.hydra_internals``), pinned:
this fails when the pinned hydra-core changes the expansion of a sweep."""
from __future__ import annotations

from importlib.metadata import version

from pipeline.config.hydra_internals import sweep_jobs


def test_the_pinned_hydra_is_the_one_the_module_was_written_for():
    assert version("hydra-core") == "1.3.8"


def test_a_sweep_expands_into_the_product_of_its_values_in_hydras_job_order():
    jobs = sweep_jobs(["model.gamma=3,4", "solver.ds=0.02,0.01", "+experiment=two_obstacles"])
    assert jobs == [
        "model.gamma=3 solver.ds=0.02 +experiment=two_obstacles",
        "model.gamma=3 solver.ds=0.01 +experiment=two_obstacles",
        "model.gamma=4 solver.ds=0.02 +experiment=two_obstacles",
        "model.gamma=4 solver.ds=0.01 +experiment=two_obstacles",
    ]
    assert sweep_jobs(["model.gamma=7"]) == ["model.gamma=7"]
    assert sweep_jobs(["model.gamma=range(3,6)"]) == [f"model.gamma={g}" for g in (3, 4, 5)]
