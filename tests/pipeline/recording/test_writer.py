"""The writer process: it outlives stop signals and a killed run, and its death is reported, never hidden."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import psutil
import pytest

from pipeline.recording import writer_start
from pipeline.recording.recording import BATCH, RecordingFailed, RunRecording
from pipeline.recording.replay import RecordingError, metrics_table, properties

from tests.pipeline.recording.recording_runs import TWO_DISCS

LONG = ["+experiment=two_obstacles", "solver.ds=0.005"]  # ~1780 steps: seconds of work to kill


def writers() -> list[psutil.Process]:
    """The writer processes this test process started."""
    return [child for child in psutil.Process().children() if "pipeline.recording.writer" in " ".join(child.cmdline())]


def test_the_run_s_stop_signals_do_not_reach_the_writer(tmp_path, contact_run):
    recording = RunRecording(tmp_path / "r.rrd", scene=TWO_DISCS, effects=contact_run.summary.effects, config={},
                             version="0.1.0")
    (writer,) = writers()
    half = len(contact_run.records) // 2
    for record in contact_run.records[:half]:
        recording.log_step(record)
    for signum in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):  # what Ctrl-C or a batch system sends a job
        writer.send_signal(signum)
    for record in contact_run.records[half:]:
        recording.log_step(record)
    recording.close(contact_run.summary)
    assert metrics_table(tmp_path / "r.rrd")["step"].tolist() == [r.step for r in contact_run.records]


def test_a_writer_that_died_is_reported_at_close(tmp_path, contact_run):
    recording = RunRecording(tmp_path / "r.rrd", scene=TWO_DISCS, effects=contact_run.summary.effects, config={},
                             version="0.1.0")
    (writer,) = writers()
    writer.kill()  # not waited for here: close() reaps it
    for record in contact_run.records:
        recording.log_step(record)
    with pytest.raises(RecordingFailed, match="writer exited with status -9"):
        recording.close(contact_run.summary)
    assert not writers()


def replayed(path, timeout: float = 120):
    """The metrics table of ``path`` once the writer has finished it."""
    end = time.monotonic() + timeout
    while True:
        try:
            return metrics_table(path)
        except RecordingError:
            assert time.monotonic() < end, f"{path} was not finished"
            time.sleep(0.2)


def test_a_killed_run_leaves_a_readable_recording_of_the_steps_handed_over(tmp_path):
    run = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "pipeline", *LONG, f"hydra.run.dir={run}"], cwd=tmp_path,
                            env={**os.environ, "CI": "1"}, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    partial = run / "metrics.partial.csv"
    end = time.monotonic() + 300
    while not (partial.exists() and len(partial.read_text().splitlines()) > 2 * BATCH):
        assert proc.poll() is None and time.monotonic() < end, proc.stderr.read()
        time.sleep(0.05)
    proc.kill()
    proc.communicate(timeout=60)
    table = replayed(run / "recording.rrd")
    assert len(table) % BATCH == 0 and len(table) >= BATCH  # whole batches
    kept = pd.read_csv(partial)  # the metrics table gets the rows in flushes of its own
    n = min(len(kept), len(table))
    np.testing.assert_array_equal(table["E_before"][:n], kept["E_before"][:n])
    summary = properties(run / "recording.rrd")["summary"]
    assert summary["status"] == "interrupted" and summary["steps"] == table["step"].iloc[-1]


COPY_INPUT = "import shutil, sys; shutil.copyfileobj(sys.stdin.buffer, open(sys.argv[1], 'wb')); print('{\"error\": null}')"
SERVE = ("import io, sys; from pipeline.recording.writer import serve; serve(open(sys.argv[1], 'rb'), io.StringIO()); "
         "print(sorted(m for m in sys.modules if m.split('.')[0] in ('stemsolver', 'numba', 'scipy', 'omegaconf')))")


def test_the_writer_reads_the_run_s_messages_without_importing_the_solver(tmp_path, monkeypatch, contact_run):
    """What the run sends is builtins and numpy only: unpickling an object of the solver would import it
    (numba, scipy: a second of the writer's time, which a short run waits for at its close)."""
    messages = tmp_path / "messages"
    monkeypatch.setattr(writer_start, "_early", subprocess.Popen([sys.executable, "-c", COPY_INPUT, str(messages)],
                                                                  stdin=subprocess.PIPE, stdout=subprocess.PIPE))
    recording = RunRecording(tmp_path / "r.rrd", scene=TWO_DISCS, effects=contact_run.summary.effects, config={},
                             version="0.1.0")
    for record in contact_run.records:
        recording.log_step(record)
    recording.close(contact_run.summary)
    served = subprocess.run([sys.executable, "-c", SERVE, str(messages)], cwd=tmp_path, text=True,
                            capture_output=True, timeout=300)
    assert served.returncode == 0, served.stderr
    assert served.stdout.strip() == "[]"
    assert metrics_table(tmp_path / "r.rrd")["step"].tolist() == [r.step for r in contact_run.records]
