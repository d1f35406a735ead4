"""The studies name experiments of ``conf/experiment/``; none redefines a scene or a final time.

The accuracy study, the CI reference suite, the pictures and the phase maps each
list the runs they make.  Each run names one experiment; what it adds is a
resolution (``solver.ds``, the study's own business) or a model parameter of the
paper's case (``model.gamma``), never a scene, a final time or another solver
setting.  A variant that differs (the accuracy study's shorter Simulation 2) is an
experiment file of its own that composes the base experiment and sets what differs.
"""
from __future__ import annotations

import pytest
from omegaconf import OmegaConf

from pipeline.config.schema import experiment_names
from pipeline.studies import accuracy, pictures, reference
from pipeline.studies.phase import MAPS
from pipeline.studies.reference import compose_config

#: What a study may add to an experiment: its resolution, the paper's parameter values.
ALLOWED = ("solver.ds", "model.gamma", "recording")


def runs() -> dict[str, tuple[str, ...]]:
    """Every run of every study: a label and its overrides."""
    listed = {f"accuracy {name}": (f"+experiment={experiment}",) for name, experiment in accuracy.SCENES.items()}
    listed |= {f"reference {i}": case for i, case in enumerate(reference.SUITE)}
    listed |= {f"picture {p.name}": (f"+experiment={p.experiment}", *p.overrides) for p in pictures.PICTURES}
    listed |= {f"phase {name}": m.overrides for name, m in MAPS.items()}
    return listed


@pytest.mark.parametrize(("label", "overrides"), runs().items(), ids=list(runs()))
def test_a_study_run_names_one_experiment_and_adds_no_scene_nor_final_time(label, overrides):
    named = [o.partition("=")[2] for o in overrides if o.startswith("+experiment=")]
    assert len(named) == 1 and named[0] in experiment_names(), f"{label}: {overrides}"
    added = [o.partition("=")[0].lstrip("+~") for o in overrides if not o.startswith("+experiment=")]
    assert all(key.startswith(ALLOWED) for key in added), f"{label} redefines {added}"


def test_every_study_runs_its_experiments_final_time():
    """The composed final time of a run is the one its experiment file writes (the study adds none)."""
    for label, overrides in runs().items():
        name = overrides[0].partition("=")[2]
        alone = compose_config([f"+experiment={name}", "recording=off"], ".")
        assert compose_config([*overrides, "recording=off"], ".").solver.T == alone.solver.T, label


def test_the_studys_shorter_simulation2_is_two_obstacles_stopped_at_t5():
    """Composed, the variant differs from its base experiment in its name and final time only."""
    base, short = (OmegaConf.to_container(compose_config([f"+experiment={name}", "recording=off"], "."), resolve=True)
                   for name in ("two_obstacles", "study/simulation2_t5"))
    assert short["solver"]["T"] == 5.0 and base["solver"]["T"] == 9.0
    short["solver"]["T"], short["experiment"] = base["solver"]["T"], base["experiment"]
    assert short == base
