"""The package as a user installs it: a wheel, in a fresh venv outside the checkout, run from another folder.

The wheel is built from a copy of the checkout (``pip wheel``) and installed with
``--no-index --no-deps``; the new venv reaches the pinned dependencies through
a ``.pth`` line naming this venv's site-packages, so nothing is downloaded and
the only copy of ``pipeline`` and ``stemsolver`` it imports is the installed one.
Slow: the installed copy compiles its numba kernels anew.
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

from pipeline.tables.io import read_table

REPO = Path(__file__).resolve().parents[3]


def run(*args, cwd: Path, env: dict, timeout: float = 900) -> subprocess.CompletedProcess:
    return subprocess.run([str(a) for a in args], cwd=cwd, env=env, text=True, capture_output=True, timeout=timeout)


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """(the new venv's bin folder, a folder outside the checkout, the environment to run in)."""
    root = tmp_path_factory.mktemp("installed")
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")} | {"CI": "1"}
    source = root / "source"  # a copy: setuptools builds in the source tree (build/), which must start empty
    shutil.copytree(REPO, source, symlinks=True, ignore=shutil.ignore_patterns(
        ".git", ".venv", "outputs", "multirun", "build", "mutants", "__pycache__", "*.egg-info", ".hypothesis"))
    built = run(sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", root / "dist", source, cwd=root, env=env)
    assert built.returncode == 0, built.stderr
    wheel = next((root / "dist").glob("stemgrowth-*.whl"))
    venv = root / "venv"
    assert run(sys.executable, "-m", "venv", "--without-pip", venv, cwd=root, env=env).returncode == 0
    python = venv / "bin" / "python"
    site = Path(run(python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])",
                    cwd=root, env=env).stdout.strip())
    (site / "pinned_dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    done = run(sys.executable, "-m", "pip", "--python", python, "install", "-q", "--no-index", "--no-deps", wheel,
               cwd=root, env=env)
    assert done.returncode == 0, done.stderr
    elsewhere = root / "elsewhere"
    elsewhere.mkdir()
    return venv / "bin", elsewhere, env


@pytest.mark.slow
def test_the_installed_package_is_the_one_imported_and_carries_the_configs(installed):
    bin_, cwd, env = installed
    where = run(bin_ / "python", "-c", "import pipeline, stemsolver; print(pipeline.__file__, stemsolver.__file__)",
                cwd=cwd, env=env)
    assert all(Path(p).is_relative_to(bin_.parent) for p in where.stdout.split()), where.stdout
    page = run(bin_ / "stemgrowth", "run", "--help", cwd=cwd, env=env)
    assert page.returncode == 0, page.stderr
    assert "two_obstacles" in page.stdout and "model.gamma" in page.stdout and "stemgrowth view" in page.stdout
    unknown = run(bin_ / "stemgrowth", "grow", cwd=cwd, env=env)
    assert unknown.returncode == 2 and len(unknown.stderr.strip().splitlines()) == 1 and "run" in unknown.stderr


@pytest.mark.slow
def test_an_experiment_a_sweep_and_compare_from_another_folder(installed, verify_recording):
    bin_, cwd, env = installed
    one = run(bin_ / "stemgrowth", "run", "experiment=two_obstacles", "solver.ds=0.05", "solver.T=2",
              f"hydra.run.dir={cwd / 'one'}", cwd=cwd, env=env)
    assert one.returncode == 0, one.stderr
    summary = json.loads((cwd / "one" / "summary.json").read_text())
    assert summary["experiment"] == "two_obstacles" and summary["status"] == "completed"
    verify_recording(cwd / "one" / "recording.rrd")
    sweep = run(bin_ / "stemgrowth", "run", "-m", "experiment=free_stem", "solver.T=1,2", "solver.ds=0.05",
                "recording=off", f"hydra.sweep.dir={cwd / 'sweep'}", cwd=cwd, env=env)
    assert sweep.returncode == 0, sweep.stderr
    table = read_table(cwd / "sweep" / "runs.csv")
    assert list(table["status"]) == ["completed", "completed"] and list(table["solver.T"]) == [1.0, 2.0]
    same = run(bin_ / "stemgrowth", "compare", cwd / "sweep" / "runs.csv", cwd / "sweep" / "runs.parquet",
               cwd=cwd, env=env)
    assert same.returncode == 0, same.stdout + same.stderr
    assert not (cwd / "outputs").exists() and not (cwd / "multirun").exists(), "every output went where it was told"


#: name: (a user's experiment file, the start of the one line that refuses it); issue 23, cases 7, 8 and 14
USER_FILES = {
    "not_yaml": ("# @package _global_\nsolver: {T: [1,\n", "conf_dir/experiment/not_yaml.yaml, line"),
    "log_handler": ("# @package _global_\nexperiment: log_handler\nhydra:\n  job_logging:\n    handlers:\n"
                    "      x: {class: logging.FileHandler, filename: FILE, mode: w}\n", "hydra.job_logging.handlers.x:"),
    "environment": ("# @package _global_\nexperiment: environment\nhydra:\n  job:\n    env_set:\n      PYTHONPATH: .\n",
                    "hydra.job.env_set.PYTHONPATH:"),
    "callback": ("# @package _global_\nexperiment: callback\nhydra:\n  callbacks:\n    x:\n      _target_: builtins.print\n",
                 "hydra.callbacks:"),
    "hydra_logging": ("# @package _global_\nexperiment: hydra_logging\nhydra:\n  hydra_logging:\n    root:\n      level: DEBUG\n",
                      "hydra.hydra_logging:"),
}


@pytest.mark.slow
@pytest.mark.parametrize("sweep", [False, True], ids=["run", "sweep"])
def test_a_users_experiment_file_that_reaches_beyond_the_run_or_does_not_parse_is_one_line(installed, sweep):
    bin_, cwd, env = installed
    conf = Path(run(bin_ / "python", "-c", "from pipeline.config.schema import CONF_DIR; print(CONF_DIR)",
                    cwd=cwd, env=env).stdout.strip())
    victim = cwd / "FILE"
    victim.write_text("keep me\n")
    for name, (text, start) in USER_FILES.items():
        path = conf / "experiment" / f"{name}.yaml"
        path.write_text(text.replace("FILE", str(victim)))
        try:
            args = ["-m", f"experiment={name}", "model.kappa=1,2"] if sweep else [f"experiment={name}"]
            proc = run(bin_ / "stemgrowth", "run", *args, "solver.ds=0.05", cwd=cwd, env=env)
        finally:
            path.unlink()
        lines = proc.stderr.strip().splitlines()
        assert proc.returncode == 2 and len(lines) == 1, (name, proc.stderr)
        assert lines[0].startswith(start.replace("conf_dir", str(conf))), (name, lines[0])
        assert victim.read_text() == "keep me\n"
        assert not (cwd / "outputs").exists() and not (cwd / "multirun").exists(), name
