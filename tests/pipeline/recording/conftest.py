"""Small runs of the solver and their recordings, shared by the recording tests."""
from __future__ import annotations

import pytest

from stemsolver import Model, SolverOptions, simulate

from tests.pipeline.recording.recording_runs import COARSE, CONFIG, FREE, TWO_DISCS, VINE, write_recording


@pytest.fixture(autouse=True)
def _no_analytics(monkeypatch):
    """Rerun's analytics stay off in every process a test starts."""
    monkeypatch.setenv("CI", "1")


@pytest.fixture(scope="session")
def contact_run():
    run = simulate(TWO_DISCS, VINE, COARSE)
    assert "contact" in run.summary.effects and any(len(r.chi) for r in run.records)
    return run


@pytest.fixture(scope="session")
def free_run():
    return simulate(FREE, Model(beta=0.5, kappa=1.0), SolverOptions(ds=0.05, T=1.5))


@pytest.fixture(scope="session")
def contact_rrd(contact_run, tmp_path_factory):
    return write_recording(tmp_path_factory.mktemp("contact") / "recording.rrd", TWO_DISCS, contact_run,
                           config=CONFIG)


@pytest.fixture(scope="session")
def free_rrd(free_run, tmp_path_factory):
    return write_recording(tmp_path_factory.mktemp("free") / "recording.rrd", FREE, free_run,
                           config={"experiment": "free_stem"})
