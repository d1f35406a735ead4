"""The check pipeline's parts on their own: the command line's normal form, the allowlist of Hydra settings,
the scan of config files, a composition error as one line, and the ``--help`` page made from the schema."""
from __future__ import annotations

import dataclasses

import pytest
from omegaconf import OmegaConf

from pipeline.config import checks, help as help_page
from pipeline.config.compose import compose
from pipeline.config.schema import ModelConf, RecordingConf, SolverConf, StemConf, experiment_names
from stemsolver import ConfigError


@pytest.mark.parametrize("given, normal", [
    ("experiment=two_obstacles", "+experiment=two_obstacles"),
    ("+experiment=two_obstacles", "+experiment=two_obstacles"),
    ("scene.obstacles[0].radius=-1", "scene.obstacles.0.radius=-1"),
    ("+scene.obstacles[1].center=[0,1]", "+scene.obstacles.1.center=[0,1]"),
    ("solver.T=[1]", "solver.T=[1]"),  # a list value is a value, not an index
    ("-m", "-m"),
])
def test_the_command_line_is_written_as_hydra_reads_it(given, normal):
    assert checks.normalise([given]) == [normal]


def test_both_forms_of_experiment_and_of_a_list_entry_compose_the_same_config(tmp_path):
    plain = compose(["experiment=two_obstacles", "scene.obstacles[1].radius=0.9"], tmp_path)
    hydra = compose(["+experiment=two_obstacles", "scene.obstacles.1.radius=0.9"], tmp_path)
    assert OmegaConf.to_container(plain) == OmegaConf.to_container(hydra)
    assert plain.experiment == "two_obstacles" and plain.scene.obstacles[1].radius == 0.9


@pytest.mark.parametrize("override", ["hydra.run.dir=x", "hydra.sweep.dir=x", "hydra.sweep.subdir=y", "hydra.job.name=a",
                                      "hydra.verbose=true", "hydra/launcher=joblib", "hydra.launcher.n_jobs=2",
                                      "+hydra.sweeper.params.model.gamma=1,2"])
def test_the_documented_hydra_settings_pass(override):
    checks.check_overrides([override])


@pytest.mark.parametrize("override", ["hydra.job.chdir=true", "hydra.output_subdir=null", "hydra.mode=MULTIRUN",
                                      "hydra.searchpath=[file:///tmp]", "+hydra.job.env_set.A=1", "~hydra.callbacks.check",
                                      "hydra/job_logging=none", "hydra/hydra_logging=disabled", "hydra.help.template=x"])
def test_every_other_hydra_setting_is_refused_naming_it(override):
    with pytest.raises(ConfigError) as error:
        checks.check_overrides([override])
    key = override.lstrip("+~").partition("=")[0]
    assert error.value.field == key and "\n" not in str(error.value)


FROM_A_FILE = {  # what a user's experiment file may add under hydra, and the key the refusal names
    "a log handler": ({"job_logging": {"handlers": {"x": {"class": "logging.FileHandler", "filename": "/f"}}}},
                      "hydra.job_logging.handlers.x"),
    "the log file moved": ({"job_logging": {"handlers": {"file": {"filename": "/f"}}}},
                           "hydra.job_logging.handlers.file.filename"),
    "an environment": ({"job": {"env_set": {"PYTHONPATH": "."}}}, "hydra.job.env_set.PYTHONPATH"),
    "a copied environment": ({"job": {"env_copy": ["HOME"]}}, "hydra.job.env_copy"),
    "a callback": ({"callbacks": {"x": {"name": 1}}}, "hydra.callbacks.x"),
    "Hydra's logging": ({"hydra_logging": {"root": {"level": "DEBUG"}}}, "hydra.hydra_logging.root.level"),
}


@pytest.mark.parametrize("case", FROM_A_FILE)
def test_a_composed_config_that_reaches_beyond_the_run_is_refused(case, tmp_path):
    """The composed config as Hydra makes it from a file that sets ``hydra.*`` (merged here into the product's)."""
    node, key = FROM_A_FILE[case]
    cfg = compose(["experiment=two_obstacles"], hydra=True)
    OmegaConf.set_struct(cfg, False)  # as a file under conf/ adds keys (a structured config refuses them here)
    cfg = OmegaConf.merge(cfg, {"hydra": node})
    with pytest.raises(ConfigError) as error:
        checks.check(cfg)
    assert error.value.field == key


def test_the_product_s_own_configs_pass_the_hydra_check_with_every_launcher():
    for launcher in ("basic", "joblib", "submitit_local", "slurm"):
        checks.check(compose(["experiment=free_stem", f"hydra/launcher={launcher}"], hydra=True))


def test_the_sweeps_that_pass_a_stop_signal_on_are_those_whose_jobs_are_child_processes():
    """The launchers' targets as the installed plugins name them (a renamed class fails here, not silently)."""
    from pipeline.config.callbacks import jobs_in_child_processes

    children = {launcher: jobs_in_child_processes(compose(["experiment=free_stem", f"hydra/launcher={launcher}"],
                                                          hydra=True).hydra)
                for launcher in ("basic", "joblib", "submitit_local", "slurm")}
    assert children == {"basic": False, "joblib": True, "submitit_local": True, "slurm": False}


@pytest.mark.parametrize("path, text, key", [
    ("experiment/a.yaml", "# @package _global_\nhydra:\n  callbacks:\n    x: {}\n", "hydra.callbacks"),
    ("experiment/b.yaml", "# @package _global_\nhydra:\n  hydra_logging:\n    version: 1\n", "hydra.hydra_logging"),
    ("hydra/hydra_logging/mine.yaml", "version: 1\n", None),  # a group file: its package is hydra.hydra_logging
])
def test_a_config_file_that_sets_what_hydra_acts_on_before_the_callbacks_is_refused(tmp_path, path, text, key):
    (tmp_path / "config.yaml").write_text("hydra:\n  callbacks: {}\n")  # the primary config may
    (tmp_path / path).parent.mkdir(parents=True)
    (tmp_path / path).write_text(text)
    if key is None:  # the file names no guarded word: nothing to refuse, Hydra would only use it if chosen
        checks.check_config_files(tmp_path)
        return
    with pytest.raises(ConfigError, match=rf"^{key}: is set in {tmp_path.name}/{path}"):
        checks.check_config_files(tmp_path)


@pytest.mark.parametrize("overrides, key, words", [
    (["solver.ds=fine"], "solver.ds", "could not be converted to Float"),
    (["fine=1"], "fine", "Could not override 'fine'"),
    (["scene=nope"], "config", "Could not find 'scene/nope'"),
    (["model.beta=[1"], "model.beta", "cannot be parsed"),
    (["solver.dss=1"], "solver.dss", "did you mean solver.ds?"),
])
def test_a_config_that_cannot_be_composed_is_one_line_naming_the_key(overrides, key, words, tmp_path):
    with pytest.raises(ConfigError) as error:
        compose(overrides, tmp_path)
    assert error.value.field == key and words in str(error.value) and "\n" not in str(error.value)


@pytest.mark.parametrize("schema", [ModelConf, SolverConf, RecordingConf, StemConf], ids=lambda c: c.__name__)
def test_every_parameter_has_a_meaning_from_a_docstring(schema):
    """The help page is derived: a field added without its ``name: meaning`` entry fails here."""
    rows = {key.rpartition(".")[2]: (default, unit, meaning) for key, default, unit, meaning in help_page.parameters()
            if key.startswith(("model.", "solver.", "recording.", "scene.stem."))
            and help_page.GROUPS[key.rpartition(".")[0]][0] is schema}
    assert set(rows) == {f.name for f in dataclasses.fields(schema)}
    assert all(meaning for _, _, meaning in rows.values())


def test_the_help_page_lists_every_experiment_parameter_and_command():
    from pipeline.cli import VERBS

    page = help_page.help_text().replace("$$", "$")
    assert all(f"  {name} " in page for name in experiment_names())
    for key, default, unit, meaning in help_page.parameters():
        line = next(line for line in page.splitlines() if line.strip().startswith(key + " "))
        assert default in line and unit in line and meaning[:40] in line
    assert all(f"stemgrowth {verb}" in page for verb in VERBS)
    solver = {f.name: f.default for f in dataclasses.fields(SolverConf)}
    assert next(row for row in help_page.parameters() if row[0] == "solver.ds")[1] == str(solver["ds"])


def test_the_help_page_is_what_hydra_prints(start_cli, tmp_path):
    proc = start_cli("pipeline", "--help", cwd=tmp_path)
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    assert out.strip() == help_page.help_text().replace("$$", "$").strip()
    assert "model_schema" not in out and list(tmp_path.iterdir()) == []
