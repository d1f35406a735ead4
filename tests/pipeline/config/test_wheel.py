"""The package as a user installs it: a wheel, in a fresh venv outside the checkout, run from another folder.

The wheel is built from the checkout (``pip wheel``) and installed with
``--no-index --no-deps``; the new venv reaches the pinned dependencies through
a ``.pth`` line naming this venv's site-packages, so nothing is downloaded and
the only copy of ``pipeline`` and ``stemsolver`` it imports is the installed one.
Slow: the installed copy compiles its numba kernels anew.
"""
from __future__ import annotations

import json
import os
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
    built = run(sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", root / "dist", REPO, cwd=root, env=env)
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
