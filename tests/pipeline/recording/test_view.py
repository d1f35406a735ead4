"""``python -m pipeline.recording.view RUN [--web]``: a finished run in the viewer, one line for what it
cannot open, and no viewer left behind however the command ends."""
from __future__ import annotations

import signal
import socket
import subprocess
import sys
import time

import numpy as np
import psutil
import pytest

from pipeline.recording import view
from pipeline.recording.blueprint import STEM_COLOR
from pipeline.studies.pictures import COLOR_TOLERANCE

from tests.conftest import CLI_ENV
from tests.pipeline.recording.browser import BrowserUnavailable, screenshot_when

VIEW = [sys.executable, "-m", "pipeline.recording.view"]


def viewers_of(path) -> list[psutil.Process]:
    """The viewer processes of this machine that serve ``path``."""
    found = []
    for proc in psutil.process_iter(["cmdline"]):
        cmdline = proc.info["cmdline"] or []
        if cmdline and cmdline[0].endswith("rerun") and str(path) in cmdline:
            found.append(proc)
    return found


def gone(path, timeout: float = 30) -> bool:
    end = time.monotonic() + timeout
    while viewers_of(path) and time.monotonic() < end:
        time.sleep(0.1)
    return not viewers_of(path)


def first_line(proc: subprocess.Popen, timeout: float = 120) -> str:
    end = time.monotonic() + timeout
    line = ""
    while not line:
        assert proc.poll() is None and time.monotonic() < end, proc.stderr.read()
        line = proc.stdout.readline()
    return line


@pytest.mark.parametrize("content, problem", [(None, "no such file"), (b"not a recording" * 50, "unreadable")])
def test_a_missing_or_damaged_recording_is_one_line_and_exit_2(tmp_path, capsys, content, problem):
    path = tmp_path / "recording.rrd"
    if content is not None:
        path.write_bytes(content)
    assert view.main([str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("view: ") and problem in err


def test_a_taken_port_is_one_line_and_exit_2(contact_rrd, capsys):
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        assert view.main([str(contact_rrd), "--web", "--web-port", str(taken.getsockname()[1])]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--web-port" in err and "in use" in err
    assert not viewers_of(contact_rrd.resolve())


def test_the_native_viewer_without_a_display_points_to_web(contact_rrd, capsys, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert view.main([str(contact_rrd)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "display" in err and "--web" in err


def stem_drawn(rgb: np.ndarray) -> bool:
    return int(np.count_nonzero(np.abs(rgb - np.array(STEM_COLOR)).sum(axis=-1) < COLOR_TOLERANCE)) >= 300


def test_web_serves_the_finished_run_on_localhost_in_its_default_layout_and_ctrl_c_stops_it(contact_rrd):
    """The default layout in a real browser: the stem drawn, in the stem view that takes the left
    three fifths of the window (the plots' tabs beside it)."""
    proc = subprocess.Popen([*VIEW, str(contact_rrd), "--web"], env=CLI_ENV, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        line = first_line(proc)
        assert line.startswith(f"viewing {contact_rrd.resolve()} at http://127.0.0.1:")
        url = line.split()[3]
        (server,) = viewers_of(contact_rrd.resolve())
        assert {c.laddr.ip for c in server.net_connections(kind="inet") if c.status == psutil.CONN_LISTEN} == {"127.0.0.1"}
        try:
            rgb, seconds = screenshot_when(url, stem_drawn)
        except BrowserUnavailable as reason:
            pytest.skip(str(reason))
        assert stem_drawn(rgb), f"no stem in the browser after {seconds:.0f} s"
        stem = np.abs(rgb - np.array(STEM_COLOR)).sum(axis=-1) < COLOR_TOLERANCE
        columns = np.flatnonzero(stem.any(axis=0))
        assert columns.max() < 0.6 * rgb.shape[1], "the stem is drawn in the view on the left"
    finally:
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=60)
    assert proc.returncode == 0
    assert gone(contact_rrd.resolve())


@pytest.mark.parametrize("how", ["SIGTERM", "the command killed", "its parent killed"])
def test_no_viewer_outlives_the_command(contact_rrd, tmp_path, how):
    path = tmp_path / "run.rrd"
    path.write_bytes(contact_rrd.read_bytes())
    command = [*VIEW, str(path), "--web"]
    if how == "its parent killed":  # a shell whose child is the command
        parent = subprocess.Popen(["sh", "-c", " ".join(command) + " & wait"], env=CLI_ENV, text=True,
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        first_line(parent)
        parent.kill()
        parent.communicate(timeout=60)
    else:
        proc = subprocess.Popen(command, env=CLI_ENV, text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        first_line(proc)
        assert viewers_of(path)
        proc.send_signal(signal.SIGTERM) if how == "SIGTERM" else proc.kill()
        proc.communicate(timeout=60)
    assert gone(path), f"a viewer outlived the command ({how})"
