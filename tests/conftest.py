"""Shared fixtures: composing experiment configs and running the command line as a user does."""
from __future__ import annotations

import os
import resource
import signal
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
CLI_ENV = {**os.environ, "CI": "1"}  # Rerun analytics off, no progress bar


def file_size_limit(size: int):
    """A full disk in miniature, for ``preexec_fn``: the child's files stop growing at ``size`` bytes
    (``ulimit -f``; SIGXFSZ ignored, so that a write past it fails with EFBIG instead of killing the child)."""
    def limit():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (size, size))
    return limit


@pytest.fixture(scope="session")
def compose_experiment():
    """``compose_experiment(overrides, output_dir)``: the config ``python -m pipeline OVERRIDES`` runs."""
    from pipeline.config.compose import compose as compose_config

    return compose_config


@pytest.fixture(scope="session")
def start_cli():
    """``start_cli(module, *args, cwd=...)``: start ``python -m MODULE ARGS`` with CI=1; a Popen.

    Tests start several at once and wait for all (each start costs about a second).
    """
    def start(module: str, *args: str, cwd: Path) -> subprocess.Popen:
        return subprocess.Popen([sys.executable, "-m", module, *args], cwd=cwd, env=CLI_ENV, text=True,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE)

    return start


@pytest.fixture(scope="session")
def verify_recording():
    """``verify_recording(path)``: assert the .rrd is complete and readable (``rerun rrd verify``;
    a truncated file fails for its missing footer)."""
    rerun = Path(sys.executable).parent / "rerun"

    def verify(path: Path) -> None:
        result = subprocess.run([str(rerun), "rrd", "verify", str(path)], capture_output=True, text=True,
                                timeout=120, env=CLI_ENV)
        assert result.returncode == 0, result.stderr

    return verify
