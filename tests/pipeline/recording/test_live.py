"""Watching a run live: ``recording.live=spawn|serve|connect``, always on 127.0.0.1, the .rrd always written."""
from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time

import numpy as np
import psutil
import pytest

from pipeline.recording import viewer
from pipeline.run.experiment import run_experiment
from pipeline.studies.pictures import COLOR_TOLERANCE
from pipeline.recording.blueprint import STEM_COLOR
from pipeline.recording.replay import metrics_table
from pipeline.tables.io import read_table
from stemsolver import ConfigError, StepBlock

from tests.pipeline.recording.browser import BrowserUnavailable, screenshot_when
from tests.pipeline.recording.recording_runs import TWO_DISCS

SMALL = ["+experiment=two_obstacles", "solver.ds=0.05", "solver.T=2"]


def listening_addresses(process: psutil.Process) -> set[str]:
    """The IP addresses on which ``process`` and its descendants listen (TCP)."""
    addresses = set()
    for proc in [process, *process.children(recursive=True)]:
        try:
            connections = proc.net_connections(kind="inet")
        except psutil.NoSuchProcess:
            continue
        addresses |= {c.laddr.ip for c in connections if c.status == psutil.CONN_LISTEN}
    return addresses


@pytest.mark.parametrize("overrides, field", [
    (["recording.live=nope"], "recording.live"),
    (["recording.live=connect"], "recording.url"),
    (["recording.live=connect", "recording.url=http://example/x"], "recording.url"),
    (["recording.live=serve", "recording=off"], "recording.live"),
])
def test_bad_live_options_stop_before_the_solve(compose_experiment, tmp_path, overrides, field):
    row = run_experiment(compose_experiment(SMALL + overrides, tmp_path), overrides)
    assert row["status"] == "failed" and row["steps"] == 0 and field in row["message"]
    assert "\n" not in row["message"] and not (tmp_path / "recording.rrd").exists()


def test_unreachable_viewer_url_is_one_line_before_the_solve(tmp_path):
    url = viewer.grpc_url(viewer.free_port())  # nothing listens there
    command = [sys.executable, "-m", "pipeline", *SMALL, "recording.live=connect", f"recording.url={url}",
               f"hydra.run.dir={tmp_path}"]
    done = subprocess.run(command, capture_output=True, text=True, timeout=300, env={**os.environ, "CI": "1"})
    assert done.returncode == 1
    last = done.stderr.strip().splitlines()[-1]
    assert last.startswith("failed: recording.url") and url in last
    assert not (tmp_path / "recording.rrd").exists() and not (tmp_path / "metrics.csv").exists()


def test_spawn_starts_a_viewer_on_localhost(monkeypatch):
    started = {}

    def fake_start(command, ports, *, what, timeout=viewer.START_TIMEOUT):
        started.update(command=command, ports=ports)

    monkeypatch.setattr(viewer, "start", fake_start)
    monkeypatch.setenv("DISPLAY", ":0")
    live = viewer.open_live("spawn", port=0)
    command = started["command"]
    assert command[command.index("--bind") + 1] == "127.0.0.1" and "0.0.0.0" not in command
    port = int(command[command.index("--port") + 1])
    assert started["ports"] == (port,) and live.url == f"rerun+http://127.0.0.1:{port}/proxy"


def test_spawn_without_a_display_says_so(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(ConfigError, match="recording.live.*display.*recording.live=serve"):
        viewer.open_live("spawn")


def test_a_taken_port_is_refused():
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        with pytest.raises(ConfigError, match="recording.port.*in use"):
            viewer.open_live("serve", port=taken.getsockname()[1])


def test_connect_streams_to_a_running_viewer_and_writes_the_file(compose_experiment, tmp_path):
    port = viewer.free_port()
    server = viewer.start([viewer.rerun_command(), "--serve-grpc", "--bind", "127.0.0.1", "--port", str(port)],
                          (port,), what="gRPC server")
    try:
        overrides = ["recording.live=connect", f"recording.url={viewer.grpc_url(port)}"]
        row = run_experiment(compose_experiment(SMALL + overrides, tmp_path), overrides)
        assert listening_addresses(psutil.Process(server.pid)) == {"127.0.0.1"}
    finally:
        viewer.stop(server)
    assert row["status"] == "completed"
    table = metrics_table(tmp_path / "recording.rrd")
    np.testing.assert_array_equal(table["E_before"], read_table(tmp_path / "metrics.parquet")["E_before"])


def line_starting(stream, prefix: str) -> str:
    """The first line of ``stream`` that starts with ``prefix`` (the app's log lines come before)."""
    for line in stream:
        if line.startswith(prefix):
            return line
    raise AssertionError(f"no line starting with {prefix!r}")


def stem_drawn(rgb: np.ndarray) -> bool:
    return int(np.count_nonzero(np.abs(rgb - np.array(STEM_COLOR)).sum(axis=-1) < COLOR_TOLERANCE)) >= 300


def test_served_web_viewer_draws_the_stem_in_a_real_browser(tmp_path):
    command = [sys.executable, "-m", "pipeline", *SMALL, "recording.live=serve", "recording.port=0",
               "recording.web_port=0", f"hydra.run.dir={tmp_path}"]
    run = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                           env={**os.environ, "CI": "1"})
    try:
        url = line_starting(run.stdout, "watch the run at http://127.0.0.1:").split()[-1]
        assert url in line_starting(run.stdout, "serving the recording at")
        assert (tmp_path / "summary.json").exists()  # the run has ended and written its outputs
        assert listening_addresses(psutil.Process(run.pid)) == {"127.0.0.1"}
        try:
            rgb, seconds = screenshot_when(url, stem_drawn)
        except BrowserUnavailable as reason:
            pytest.skip(str(reason))
        assert stem_drawn(rgb), f"no stem in the browser after {seconds:.0f} s"
    finally:
        run.send_signal(signal.SIGINT)
        out, err = run.communicate(timeout=60)
    assert run.returncode == 0, err
    assert not psutil.Process().children(recursive=True) or all(
        "serve-web" not in " ".join(p.cmdline()) for p in psutil.Process().children(recursive=True))
    assert len(metrics_table(tmp_path / "recording.rrd")) == len(read_table(tmp_path / "metrics.parquet"))


def test_a_viewer_gone_mid_run_neither_holds_the_close_nor_spoils_the_file(tmp_path, contact_run):
    """The closing flush of a stream whose live viewer died returns within LIVE_FLUSH_SECONDS, names
    the viewer (``recording.live``) as the output that failed, and the .rrd file is complete."""
    from pipeline.recording import writer
    from pipeline.recording.recording import RecordingFailed, RunRecording

    port = viewer.free_port()
    server = viewer.start([viewer.rerun_command(), "--serve-grpc", "--bind", "127.0.0.1", "--port", str(port)],
                          (port,), what="gRPC server")
    path = tmp_path / "gone.rrd"
    recording = RunRecording(path, scene=TWO_DISCS, effects=contact_run.summary.effects, config={}, version="0",
                             viewer=viewer.LiveViewer("connect", viewer.grpc_url(port)))
    half = len(contact_run.records) // 2
    for record in contact_run.records[:half]:
        recording.on_block(StepBlock.of([record]))
    viewer.stop(server)
    for record in contact_run.records[half:]:
        recording.on_block(StepBlock.of([record]))
    clock = time.monotonic()
    with pytest.raises(RecordingFailed) as failed:
        recording.on_close(contact_run.summary)
    assert time.monotonic() - clock < writer.LIVE_FLUSH_SECONDS + 5
    assert failed.value.output == "recording.live"
    assert "recording.rrd is complete" in str(failed.value)
    verified = subprocess.run([viewer.rerun_command(), "rrd", "verify", str(path)], capture_output=True, text=True)
    assert verified.returncode == 0, verified.stderr
    assert metrics_table(path)["step"].tolist() == [r.step for r in contact_run.records]


@pytest.mark.parametrize("field", ["recording.port", "recording.web_port"])
def test_a_live_serve_on_a_taken_port_fails_in_one_line_before_anything_is_written(tmp_path, field):
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        run = tmp_path / "run"
        done = subprocess.run([sys.executable, "-m", "pipeline", *SMALL, "recording.live=serve",
                               f"{field}={taken.getsockname()[1]}", f"hydra.run.dir={run}"],
                              capture_output=True, text=True, timeout=300, env={**os.environ, "CI": "1"})
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"{field}: port ") and "in use" in lines[0]
    assert not run.exists()
