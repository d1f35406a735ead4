"""Every failure a user can cause on the command line: one line, the documented exit code, no run folder.

Each case is a real child process of ``python -m pipeline`` (or of a study), started together and awaited
together; a full disk is a real file-size limit, a read-only ``outputs/`` a real read-only bind mount in a
mount namespace of the child's own.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys

import pytest

from tests.conftest import CLI_ENV, file_size_limit

RUN = ("experiment=two_obstacles", "solver.ds=0.05", "solver.T=2")


def wait(proc: subprocess.Popen, timeout: float = 300) -> tuple[int, str, str]:
    out, err = proc.communicate(timeout=timeout)
    return proc.returncode, out, err


#: case: (arguments, exit code, the start of the one line); every case runs in a folder of its own, with
#: ``FILE`` a file there that nothing may touch
REFUSED = {
    # issue 23, case 9: a log handler that is not a handler, stopped before Hydra's own blocklist
    "a handler class that runs a program": (("+hydra.job_logging.handlers.x={class:subprocess.Popen,args:[touch,MADE]}",),
                                            2, "hydra.job_logging.handlers.x:"),
    # case 7: a handler that truncates a file the user can write
    "a handler that truncates a file": (("+hydra.job_logging.handlers.x={class:logging.FileHandler,filename:FILE,mode:w}",),
                                        2, "hydra.job_logging.handlers.x:"),
    "the log file moved": (("hydra.job_logging.handlers.file.filename=FILE",), 2, "hydra.job_logging.handlers.file.filename:"),
    "Hydra's own logging": (("hydra.hydra_logging.root.level=DEBUG",), 2, "hydra.hydra_logging.root.level:"),
    "another logging config": (("hydra/job_logging=disabled",), 2, "hydra/job_logging:"),
    # case 8: an environment for the jobs of a sweep
    "an environment for the jobs": (("-m", "+hydra.job.env_set.PYTHONPATH=.", "model.gamma=3,4"), 2, "hydra.job.env_set.PYTHONPATH:"),
    "an environment copied": (("hydra.job.env_copy=[HOME]",), 2, "hydra.job.env_copy:"),
    "a callback": (("+hydra.callbacks.x.name=1",), 2, "hydra.callbacks.x.name:"),
    "a setting the product does not document": (("hydra.job.chdir=true",), 2, "hydra.job.chdir:"),
    "configs from another folder": (("--config-dir", "."), 2, "--config-dir:"),
    # case 12: the README's syntax for a list entry works, and a bad value is refused by the shape's own
    # validation before the run folder is made
    "a list entry as key[0]": (("scene.obstacles[0].radius=-1",), 2, "scene.obstacles[0].radius: -1.0 must be > 0;"),
    "a zero step": (("solver.ds=0",), 2, "solver.ds: 0.0 must be > 0;"),
    "a wrong type": (("solver.ds=fine",), 2, "solver.ds:"),
    "an unknown top-level key": (("fine=1",), 2, "fine:"),
    "an override that does not parse": (("model.beta=[1",), 2, "model.beta:"),
    "sweep values in a single run": (("model.gamma=3,4",), 2, "model.gamma:"),
}


#: ``ulimit -f 2``: files stop at 2 kB.
limit_file_size = file_size_limit(2048)


@pytest.fixture(scope="module")
def refused(tmp_path_factory):
    root = tmp_path_factory.mktemp("refused")
    procs = {}
    for i, (case, (args, _, _)) in enumerate(REFUSED.items()):
        cwd = root / str(i)
        cwd.mkdir()
        (cwd / "FILE").write_text("keep me\n")
        args = [a.replace("FILE", str(cwd / "FILE")).replace("MADE", str(cwd / "MADE")) for a in args]
        procs[case] = (cwd, subprocess.Popen([sys.executable, "-m", "pipeline", *RUN[:1], *args], cwd=cwd, env=CLI_ENV,
                                             text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE))
    return {case: (cwd, *wait(proc)) for case, (cwd, proc) in procs.items()}


@pytest.mark.parametrize("case", REFUSED)
def test_a_refusal_is_one_line_with_its_exit_code_and_leaves_nothing(refused, case):
    cwd, code, out, err = refused[case]
    _, expected, start = REFUSED[case]
    lines = err.strip().splitlines()
    assert code == expected and len(lines) == 1 and lines[0].startswith(start), err
    assert (cwd / "FILE").read_text() == "keep me\n" and not (cwd / "MADE").exists()
    made = sorted(p.relative_to(cwd).as_posix() for p in cwd.rglob("*") if p.name != "FILE")
    assert made == [], "a refused command line writes nothing, no run folder"


def test_a_full_disk_at_hydras_own_files_is_one_line_and_leaves_no_run_folder(tmp_path):
    """Issue 23, case 10: ``ulimit -f 2`` makes Hydra's ``.hydra/hydra.yaml`` fail; exit 1, the folder taken away."""
    proc = subprocess.run([sys.executable, "-m", "pipeline", *RUN], cwd=tmp_path, env=CLI_ENV, text=True,
                          capture_output=True, preexec_fn=limit_file_size, timeout=300)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 1 and len(lines) == 1 and lines[0].startswith("failed: Hydra could not write"), proc.stderr
    assert "File too large" in lines[0]
    assert list(tmp_path.iterdir()) == [], "the run folder and the folders made for it are taken away"


def test_a_read_only_default_outputs_folder_is_one_line(tmp_path):
    """Issue 23, case 11: ``outputs/`` read-only (a bind mount made read-only in the child's own mount namespace,
    which root cannot write either): exit 2, one line naming hydra.run.dir."""
    unshare = shutil.which("unshare")
    if unshare is None or os.geteuid() != 0:
        pytest.skip("a read-only bind mount needs unshare and root (root ignores a folder's permissions otherwise)")
    outputs = tmp_path / "outputs"
    outputs.mkdir()
    probe = subprocess.run([unshare, "-m", "sh", "-c", f"mount --bind {outputs} {outputs} && "
                            f"mount -o remount,bind,ro {outputs}"], capture_output=True, text=True)
    if probe.returncode != 0:
        pytest.skip(f"no read-only bind mount here: {probe.stderr.strip()}")
    command = " ".join([sys.executable, "-m", "pipeline", *RUN])
    proc = subprocess.run([unshare, "-m", "sh", "-c", f"mount --bind {outputs} {outputs} && "
                           f"mount -o remount,bind,ro {outputs} && exec {command}"],
                          cwd=tmp_path, env=CLI_ENV, text=True, capture_output=True, timeout=300)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1 and lines[0].startswith("hydra.run.dir:"), proc.stderr
    assert "not writable" in lines[0] and list(outputs.iterdir()) == []


def test_a_typo_in_a_study_is_one_line(tmp_path):
    """Issue 23, case 13: ``python -m pipeline.studies phase ... solver.dss=1`` names the key, exit 2."""
    proc = subprocess.run([sys.executable, "-m", "pipeline.studies", "phase", "--map", "gamma_beta", "--ds", "0.02",
                           "--refine", "0", "--no-estimate", "--out", str(tmp_path / "out"),
                           "--runs", str(tmp_path / "cells"), "solver.dss=1"],
                          cwd=tmp_path, env=CLI_ENV, text=True, capture_output=True, timeout=300)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1, proc.stderr
    assert lines[0].startswith("phase: solver.dss:") and "did you mean solver.ds?" in lines[0]
    assert list(tmp_path.iterdir()) == []


def test_an_unknown_verb_is_one_line_and_each_verb_reaches_its_tool(tmp_path):
    from pipeline.cli import VERBS

    def stemgrowth(*args):
        return subprocess.run([sys.executable, "-m", "pipeline.cli", *args], cwd=tmp_path, env=CLI_ENV, text=True,
                              capture_output=True, timeout=300)

    unknown = stemgrowth("grow", "experiment=two_obstacles")
    assert unknown.returncode == 2 and unknown.stderr.strip().splitlines() == [
        f"stemgrowth: unknown command 'grow'; choose one of {', '.join(VERBS)}"]
    bare = stemgrowth()
    assert bare.returncode == 2 and all(verb in bare.stderr for verb in VERBS)
    for verb, prog in (("aggregate", "pipeline.tables.aggregate"), ("compare", "pipeline.tables.compare")):
        shown = stemgrowth(verb, "--help")
        assert shown.returncode == 0 and shown.stdout.startswith(f"usage: python -m {prog}"), shown.stderr
    studies = stemgrowth("study")  # the studies' own usage line: which study
    assert studies.returncode == 2 and "{accuracy,phase}" in studies.stderr
    assert list(tmp_path.iterdir()) == []
