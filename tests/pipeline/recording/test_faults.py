"""Faults of the recording, each on a real child process of ``python -m pipeline``: a stop signal at any
moment (the recording and the tables hold the same steps), a kill (the steps up to the last batch stay
readable and verified), a full disk (a real file-size limit) and a read-only run folder (a real read-only
bind mount), each ending within a bound with the documented exit code."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pipeline.recording.recording import BATCH
from pipeline.recording.replay import INCOMPLETE, main as replay_main, read
from pipeline.run.signals import exit_code
from pipeline.tables.io import FLUSH_ROWS, read_json, read_table

from tests.conftest import CLI_ENV, file_size_limit

#: 5980 steps, 1.7 s of steps on the 2-core machine: a stop sent after the first flushes lands with over a
#: second to spare (at T 12 the 1780 steps took 0.3 s, within a loaded machine's delay).
LONG = ("+experiment=two_obstacles", "solver.ds=0.005", "solver.T=30")
#: The longest a run may take to end after its fault (a run that hangs fails the test).
BOUND = 120


def start(*args: str, cwd: Path, preexec_fn=None) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "pipeline", *args], cwd=cwd, env=CLI_ENV, text=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, preexec_fn=preexec_fn)


def rows_in(path: Path) -> int:
    """Data rows of a CSV being written (0 while it does not exist)."""
    try:
        return max(len(path.read_text().splitlines()) - 1, 0)
    except FileNotFoundError:
        return 0


def wait_for_rows(proc: subprocess.Popen, partial: Path, rows: int) -> None:
    end = time.monotonic() + 300
    while rows_in(partial) < rows:
        assert proc.poll() is None, proc.stderr.read()
        assert time.monotonic() < end, "the run made no progress"
        time.sleep(0.005)


def ended(proc: subprocess.Popen) -> tuple[int, str]:
    """The exit code and stderr of ``proc``, which must end within ``BOUND`` seconds."""
    try:
        _, err = proc.communicate(timeout=BOUND)
    except subprocess.TimeoutExpired:
        proc.kill()
        raise AssertionError(f"the run did not end within {BOUND} s") from None
    return proc.returncode, err


@pytest.mark.parametrize("signum, rows", [(signal.SIGTERM, FLUSH_ROWS), (signal.SIGTERM, 2 * FLUSH_ROWS),
                                          (signal.SIGINT, 3 * FLUSH_ROWS)], ids=["SIGTERM-1", "SIGTERM-2", "SIGINT"])
def test_a_stop_at_a_table_flush_leaves_the_recording_and_the_tables_with_the_same_steps(tmp_path, signum, rows):
    """The signal is sent the moment the partial table reaches a flush's rows: a signal held during
    the table's write used to stop the run before the step reached the recording."""
    run = tmp_path / "run"
    proc = start(*LONG, f"hydra.run.dir={run}", cwd=tmp_path)
    wait_for_rows(proc, run / "metrics.partial.csv", rows)
    proc.send_signal(signum)
    code, err = ended(proc)
    assert code == 128 + signum, err
    summary = read_json(run / "summary.json")
    assert summary["status"] == "interrupted" and "output_errors" not in summary
    replay = read(run / "recording.rrd")
    assert replay.complete
    metrics = read_table(run / "metrics.parquet")
    assert replay.table["step"].tolist() == metrics["step"].tolist() == list(range(summary["steps"] + 1))
    np.testing.assert_array_equal(replay.table["E_before"], metrics["E_before"])
    assert replay.properties["summary"]["status"] == "interrupted"


def test_a_killed_run_leaves_its_steps_up_to_the_last_batch_readable_and_verified(tmp_path, capfd):
    run = tmp_path / "run"
    proc = start(*LONG, f"hydra.run.dir={run}", cwd=tmp_path)
    wait_for_rows(proc, run / "metrics.partial.csv", 2 * FLUSH_ROWS)
    proc.kill()
    ended(proc)
    replay = read(run / "recording.rrd")
    assert not replay.complete
    table = replay.table
    assert len(table) % BATCH == 0 and len(table) >= BATCH  # whole batches, each verified by its digest
    assert table["step"].tolist() == list(range(len(table)))
    kept = pd.read_csv(run / "metrics.partial.csv")  # the metrics table's own flushes
    n = min(len(kept), len(table))
    np.testing.assert_array_equal(table["E_before"][:n], kept["E_before"][:n])
    summary = replay.properties["summary"]
    assert summary["status"] == "interrupted" and summary["steps"] == table["step"].iloc[-1]
    capfd.readouterr()
    assert replay_main([str(run / "recording.rrd")]) == 0
    err = capfd.readouterr().err
    assert err.count("\n") == 1 and INCOMPLETE in err


#: A full disk in miniature: files stop growing at 200 kB.
limit_file_size = file_size_limit(200_000)


def test_a_full_disk_under_the_recording_ends_the_run_in_bound_with_the_tables_and_the_summary(tmp_path):
    """The recording outgrows the limit first (the tables of ds 0.02 stay below it)."""
    run = tmp_path / "run"
    proc = start("+experiment=two_obstacles", "solver.ds=0.02", "recording.every=1", f"hydra.run.dir={run}",
                 cwd=tmp_path, preexec_fn=limit_file_size)
    code, err = ended(proc)
    summary = read_json(run / "summary.json")
    assert (run / "recording.rrd").stat().st_size >= 200_000, "the limit must have been hit"
    assert summary["status"] == "completed" and list(summary["output_errors"].split(":"))[0] == "recording.rrd"
    assert code == exit_code(summary) == 1
    assert err.strip().splitlines()[-1].startswith("completed: ") and "recording.rrd" in err.strip().splitlines()[-1]
    assert "recording.rrd failed, the run goes on without it" in (run / "pipeline.log").read_text()
    metrics = read_table(run / "metrics.parquet")
    assert len(metrics) == summary["steps"] + 1 == 446


def test_sigterm_while_the_recording_fails_on_a_full_disk_is_honoured(tmp_path):
    run = tmp_path / "run"
    proc = start(*LONG, "recording.every=1", f"hydra.run.dir={run}", cwd=tmp_path, preexec_fn=limit_file_size)
    end = time.monotonic() + 300
    while not ((run / "recording.rrd").exists() and (run / "recording.rrd").stat().st_size >= 200_000):
        assert proc.poll() is None and time.monotonic() < end, proc.stderr.read()
        time.sleep(0.01)
    proc.send_signal(signal.SIGTERM)
    code, err = ended(proc)
    assert code == 128 + signal.SIGTERM, err
    summary = read_json(run / "summary.json")
    assert summary["status"] == "interrupted" and "recording.rrd" in summary["output_errors"]


def read_only_bind_mount(source: Path, target: Path) -> None:
    """Mount ``source`` read-only at ``target``, or skip saying why none can be made here."""
    target.mkdir()
    if os.geteuid() != 0:  # permissions hold for a user: a folder without write permission
        target.chmod(0o555)
        return
    made = subprocess.run(["mount", "--bind", "-o", "ro", str(source), str(target)], capture_output=True, text=True)
    if made.returncode != 0:
        pytest.skip(f"root ignores permissions and no read-only bind mount can be made: {made.stderr.strip()}")


def test_a_read_only_run_folder_is_refused_in_one_line_with_nothing_written(tmp_path):
    source, run = tmp_path / "source", tmp_path / "run"
    source.mkdir()
    read_only_bind_mount(source, run)
    try:
        proc = start("+experiment=two_obstacles", "solver.ds=0.05", f"hydra.run.dir={run}", cwd=tmp_path)
        code, err = ended(proc)
        assert code == 2 and len(err.strip().splitlines()) == 1, err
        assert err.startswith("hydra.run.dir: ") and "cannot be written" in err
        assert list(source.iterdir()) == []
    finally:
        if os.geteuid() == 0:
            subprocess.run(["umount", str(run)], check=True)


def test_a_live_viewer_that_dies_mid_run_is_named_and_the_file_is_complete(tmp_path, verify_recording):
    from pipeline.recording import viewer

    port = viewer.free_port()
    server = viewer.start([viewer.rerun_binary(), "--serve-grpc", "--bind", "127.0.0.1", "--port", str(port)],
                          (port,), what="gRPC server")
    run = tmp_path / "run"
    try:
        proc = start(*LONG, "recording.live=connect", f"recording.url={viewer.grpc_url(port)}",
                     f"hydra.run.dir={run}", cwd=tmp_path)
        wait_for_rows(proc, run / "metrics.partial.csv", FLUSH_ROWS)
    finally:
        viewer.stop(server)
    code, err = ended(proc)
    summary = read_json(run / "summary.json")
    assert summary["status"] == "completed" and code == exit_code(summary) == 1, err
    assert summary["output_errors"].startswith("recording.live: ") and "recording.rrd:" not in summary["output_errors"]
    log = (run / "pipeline.log").read_text()
    assert "recording.live failed" in log and "recording.rrd is complete" in log
    assert "recording.rrd failed" not in log
    verify_recording(run / "recording.rrd")
    assert len(read(run / "recording.rrd").table) == len(read_table(run / "metrics.parquet"))


def test_a_file_writer_that_never_finishes_the_file_holds_the_close_at_most_its_bound(tmp_path, monkeypatch):
    """Rerun's file sink can wait for ever to finish a file once its writer thread has stopped on a failed write
    (seen at load under a file-size limit: the run then ignored SIGTERM).  The close waits ``DISCONNECT_SECONDS``,
    says so, and takes Rerun's exit handler, which would wait the same way, off: the process still ends."""
    import threading

    from pipeline.recording import writer

    stream = writer.StreamWriter(str(tmp_path / "recording.rrd"), url=None, name="bound", config={}, version="0",
                                 dim=2, effects=("gravity",), obstacles=[], bounds=None)
    finish, never = stream.stream.disconnect, threading.Event()
    monkeypatch.setattr(stream.stream, "disconnect", never.wait)
    monkeypatch.setattr(writer, "DISCONNECT_SECONDS", 0.5)
    taken_off = []
    monkeypatch.setattr(writer.rr, "unregister_shutdown", lambda: taken_off.append(True))
    start_time = time.monotonic()
    with pytest.raises(RuntimeError, match="did not finish the file within 0.5 s"):
        stream.close({"status": "completed"})
    assert time.monotonic() - start_time < 10 and taken_off == [True]
    never.set()
    finish()
