"""Every experiment config composes against the schema and builds into solver objects."""
from __future__ import annotations

import numpy as np
import pytest
from omegaconf import OmegaConf

from pipeline.config.build import build
from pipeline.config.schema import CONF_DIR, experiment_names
from stemsolver import Simulation

BASE = ("free_stem", "simulation1_left", "simulation1_right", "two_obstacles")


def test_the_four_base_experiments_are_found():
    assert set(BASE) <= set(experiment_names())


def test_experiments_in_subfolders_are_named_by_their_path(tmp_path):
    (tmp_path / "experiment" / "hard").mkdir(parents=True)
    for name in ("experiment/a.yaml", "experiment/hard/b.yaml"):
        (tmp_path / name).write_text("# @package _global_\n")
    assert experiment_names(tmp_path) == ["a", "hard/b"]


@pytest.mark.parametrize("name", [None, *experiment_names()])
def test_experiment_composes_and_builds(name, compose_experiment, tmp_path):
    overrides = [] if name is None else [f"+experiment={name}"]
    cfg = compose_experiment(overrides, tmp_path)
    if name is not None:
        text = (CONF_DIR / "experiment" / f"{name}.yaml").read_text()
        assert text.startswith("# @package _global_"), "an experiment must be global to override the groups"
    scene, model, options = build(cfg)
    sim = Simulation(scene, model, options)
    # the solver objects hold the composed values, each read back from the config
    assert len(scene.obstacles) == len(cfg.scene.obstacles)
    for obstacle, conf in zip(scene.obstacles, cfg.scene.obstacles):
        assert conf.shape in (obstacle.name, *obstacle.aliases)
        for key in obstacle.config_fields():
            assert np.array_equal(getattr(obstacle, key), OmegaConf.to_container(conf)[key])
    assert (model.beta, model.kappa, model.alpha) == (cfg.model.beta, cfg.model.kappa, cfg.model.alpha)
    assert (model.clinging is None) != bool(cfg.model.clinging)
    if model.clinging is not None:
        assert (model.clinging.gamma, model.clinging.delta0) == (cfg.model.gamma, cfg.model.delta0)
    assert (options.ds, options.T, options.scheme) == (cfg.solver.ds, cfg.solver.T, cfg.solver.scheme)
    dt = cfg.solver.ds if cfg.solver.dt is None else cfg.solver.dt
    start = scene.stem.birth_time(model.alpha)  # t0 of (L); the steps of dt reach T, one fewer would not
    assert start + (sim.n_steps - 1) * dt < cfg.solver.T <= start + sim.n_steps * dt + 1e-9
    assert ("contact" in sim.effects) == bool(scene.obstacles)


@pytest.mark.parametrize("name", [None, *experiment_names()])
def test_an_experiment_calls_no_python_but_the_project_callbacks(name):
    """A single run is checked by a callback (pipeline.config.callbacks.CheckRun) after Hydra has instantiated the
    callbacks of its config files: the project's files name no ``_target_`` but the project's callbacks."""
    from hydra import compose, initialize_config_dir

    from pipeline.config.schema import check_targets, register

    register()
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3", job_name="pipeline"):
        cfg = compose("config", overrides=[] if name is None else [f"+experiment={name}"], return_hydra_config=True)
    check_targets(cfg)
    assert list(cfg.hydra.callbacks) == ["check", "aggregate"], "the check comes first"


TYPOS = {"scene": "+scene.stem.lenght=1", "model": "+model.gama=3", "solver": "+solver.dss=0.1",
         "recording": "+recording.evry=2"}


@pytest.mark.parametrize("group", TYPOS)
@pytest.mark.parametrize("name", experiment_names())
def test_every_experiment_refuses_an_injected_typo(name, group, compose_experiment, tmp_path):
    from stemsolver import ConfigError

    cfg = compose_experiment([f"+experiment={name}", TYPOS[group]], tmp_path)  # Hydra lets a + key through
    with pytest.raises(ConfigError) as error:
        build(cfg)
    assert error.value.field == TYPOS[group].lstrip("+").partition("=")[0]
    assert "valid keys:" in str(error.value)


def test_each_default_is_written_once_in_the_solver_option_types():
    """The schema's defaults are those of stemsolver's dataclasses, and no YAML file of a group repeats one."""
    import dataclasses

    from omegaconf import OmegaConf

    from pipeline.config.schema import ModelConf, SolverConf
    from stemsolver import Clinging, Model, SolverOptions

    solver = {f.name: f.default for f in dataclasses.fields(SolverOptions)}
    assert {f.name: f.default for f in dataclasses.fields(SolverConf)} == solver
    model = {f.name: f.default for f in dataclasses.fields(ModelConf)}
    assert {k: model[k] for k in ("beta", "kappa", "alpha", "c1", "c2")} == \
        {f.name: f.default for f in dataclasses.fields(Model) if f.name != "clinging"}
    assert {k: model[k] for k in ("gamma", "delta0")} == {f.name: f.default for f in dataclasses.fields(Clinging)}
    for group, defaults in (("solver", solver), ("model", model)):
        for path in (CONF_DIR / group).glob("*.yaml"):
            values = OmegaConf.to_container(OmegaConf.load(path))
            repeated = [k for k, v in values.items() if k != "defaults" and defaults.get(k) == v]
            assert not repeated, f"{path.name} repeats the defaults of {', '.join(repeated)}"
