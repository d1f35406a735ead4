"""The writer process started early: only for one run that may record, taken by its recording, harmless untaken."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time

import psutil
import pytest

from pipeline.recording import writer_start
from pipeline.recording.recording import RunRecording
from pipeline.recording.replay import metrics_table

from tests.pipeline.recording.recording_runs import TWO_DISCS


@pytest.fixture
def fresh_start(monkeypatch):
    """``pipeline.recording.writer_start`` with nothing started early, and a record of what ``start`` is asked for."""
    monkeypatch.setattr(writer_start, "_early", None)
    started = []
    monkeypatch.setattr(writer_start, "start", lambda: started.append(object()) or started[-1])
    return started


@pytest.mark.parametrize("argv, early", [
    (["+experiment=two_obstacles"], True),
    (["+experiment=two_obstacles", "model.gamma=4", "hydra.run.dir=x"], True),
    (["+experiment=two_obstacles", "recording=off"], False),
    (["+experiment=two_obstacles", "recording.level=off"], False),
    (["+experiment=two_obstacles", "+recording.level=off"], False),
    (["-m", "+experiment=two_obstacles", "model.gamma=3,4"], False),
    (["--multirun", "+experiment=two_obstacles"], False),
    (["+experiment=two_obstacles", "--cfg", "job"], False),
    (["--help"], False),
])
def test_the_writer_starts_early_only_for_one_run_that_may_record(fresh_start, argv, early):
    writer_start.early(argv)
    assert len(fresh_start) == early and (writer_start._early is not None) == early


def test_a_recording_takes_the_writer_started_early(tmp_path, monkeypatch, contact_run):
    monkeypatch.setattr(writer_start, "_early", None)
    writer_start.early(["+experiment=two_obstacles"])
    early = writer_start._early
    recording = RunRecording(tmp_path / "r.rrd", scene=TWO_DISCS, effects=contact_run.summary.effects, config={},
                             version="0.1.0")
    assert recording._process is early and writer_start._early is None
    for record in contact_run.records:
        recording.log_step(record)
    recording.close(contact_run.summary)
    assert metrics_table(tmp_path / "r.rrd")["step"].tolist() == [r.step for r in contact_run.records]


def test_a_writer_that_no_recording_takes_ends_without_writing_anything():
    writer = writer_start.start()
    before = set(os.listdir(writer_start.ROOT))
    writer.stdin.close()  # what the run's exit does to a writer it never used
    assert writer.wait(timeout=120) == 0
    assert json.loads(writer.stdout.read()) == {"error": None}
    assert set(os.listdir(writer_start.ROOT)) == before


def test_the_command_starts_its_writer_before_hydra_makes_the_run_directory(tmp_path):
    run = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "pipeline", "+experiment=two_obstacles", "solver.ds=0.02",
                             f"hydra.run.dir={run}"], cwd=tmp_path, env={**os.environ, "CI": "1"},
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    started = None
    end = time.monotonic() + 120
    while started is None and proc.poll() is None and time.monotonic() < end:
        started = next((child.create_time() for child in psutil.Process(proc.pid).children()
                        if "pipeline.recording.writer" in " ".join(child.cmdline())), None)
        time.sleep(0.01)
    assert proc.wait(timeout=300) == 0, proc.stderr.read()
    assert started is not None, "no writer process was seen"
    assert started < (run / ".hydra" / "config.yaml").stat().st_mtime
    assert len(metrics_table(run / "recording.rrd")) == 446
