"""``python -m pipeline.recording.replay``: the metrics table of a recording, one-line errors for bad files."""
from __future__ import annotations

import os
import struct
import subprocess
import sys

import pandas as pd
import pytest

from pipeline.recording.replay import RecordingError, main, metrics_table


def replay(path, *args) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "pipeline.recording.replay", str(path), *args], text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)


def truncated(source, target, keep: float = 0.5):
    data = source.read_bytes()
    target.write_bytes(data[: int(len(data) * keep)])
    return target


def test_command_prints_every_row_with_all_and_refuses_a_cut_file_without_verified_steps(contact_rrd, contact_run,
                                                                                         tmp_path):
    """The recording of 59 steps holds one batch, whose digest follows its curves and series: cut within
    them (at a quarter), the file has no verified step."""
    good, bad = replay(contact_rrd, "--all"), replay(truncated(contact_rrd, tmp_path / "cut.rrd", keep=0.25))
    out, err = good.communicate(timeout=120)
    assert good.returncode == 0, err
    lines = out.splitlines()
    assert lines[0].split() == list(contact_run.records[-1].scalars())  # the metrics table's columns, in order
    assert len(lines) == 1 + len(contact_run.records)
    assert [int(line.split()[0]) for line in lines[1:]] == [r.step for r in contact_run.records]
    out, err = bad.communicate(timeout=120)
    assert bad.returncode == 2 and out == ""
    assert err.count("\n") == 1 and "no RRD footer" in err and "no verified steps" in err


def test_command_prints_the_first_and_last_rows_and_a_summary(contact_rrd, contact_run, capsys):
    assert main([str(contact_rrd), "--rows", "3"]) == 0
    out = capsys.readouterr().out.splitlines()
    steps = [r.step for r in contact_run.records]
    assert out[0].split() == list(contact_run.records[-1].scalars())
    assert [int(line.split()[0]) for line in out[1:4] + out[5:8]] == steps[:3] + steps[-3:]
    assert out[4] == f"... {len(steps) - 6} rows ..."
    assert out[9] == f"{contact_rrd}: {contact_run.summary.status}"
    assert out[10] == f"{len(steps)} steps, step 0 to {steps[-1]}, t 0.1 to {contact_run.records[-1].t:.6g}"
    ranges = {line.split()[0]: line.split()[1:] for line in out[13:]}
    energy = max(r.energy for r in contact_run.records)
    assert float(ranges["energy"][1]) == pytest.approx(energy, rel=1e-5)  # printed to 6 digits


def test_help_is_plain_text_with_the_defaults(capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    text = capsys.readouterr().out
    assert "(default: 5)" in text and "``" not in text and ":class:" not in text


@pytest.mark.parametrize("content, problem", [
    (None, "no such file"),
    (b"", "an empty file"),
    (b"this is not a recording\n" * 100, "no RRD footer"),
])
def test_unreadable_files_give_one_line(tmp_path, capsys, content, problem):
    path = tmp_path / "recording.rrd"
    if content is not None:
        path.write_bytes(content)
    assert main([str(path)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.count("\n") == 1 and problem in captured.err and str(path) in captured.err
    with pytest.raises(RecordingError):
        metrics_table(path)


def test_counts_come_back_as_the_run_s_integers(contact_rrd, contact_run):
    """Step, nodes, contacts and rounds are integer columns holding the run's own counts, and the
    per-phase timings are missing exactly where the phase did not run (step 0 has no regular step)."""
    table = metrics_table(contact_rrd)
    for name in ("step", "nodes", "contacts", "pushout_iterations"):
        assert pd.api.types.is_integer_dtype(table[name]), name
        assert table[name].tolist() == [int(rec.scalars()[name]) for rec in contact_run.records], name
    assert table["contacts"].max() > 0 and table["pushout_iterations"].max() > 0
    assert table["seconds_regular"].isna().tolist() == ["regular" not in rec.seconds for rec in contact_run.records]


def damaged(source, target, offset: int, junk: bytes = b"\xa5" * 8):
    """A copy of ``source`` with the bytes at ``offset`` overwritten by ``junk``."""
    data = bytearray(source.read_bytes())
    data[offset:offset + len(junk)] = junk
    target.write_bytes(bytes(data))
    return target


def read_back_or_refused(path, capfd):
    """Replay ``path``: either exit 0 and the table, or exit 2 and one line (on file descriptor 2,
    where Rerun's own logs would go too); never anything else."""
    code = main([str(path), "--all"])
    captured = capfd.readouterr()
    assert code in (0, 2), captured.err
    if code == 2:
        assert captured.out == "" and captured.err.count("\n") == 1 and captured.err.startswith("replay: ")
        assert "Traceback" not in captured.err
    return code, captured.out


@pytest.mark.parametrize("fraction", [0.02, 0.1, 0.25, 0.4, 0.5, 0.6, 0.75, 0.9, 0.98])
def test_damaged_recording_is_read_back_identically_or_refused(contact_rrd, tmp_path, capfd, fraction):
    size = contact_rrd.stat().st_size
    expected = read_back_or_refused(contact_rrd, capfd)
    assert expected[0] == 0
    code, out = read_back_or_refused(damaged(contact_rrd, tmp_path / "bad.rrd", int(fraction * size)), capfd)
    if code == 0:  # the damage missed the numbers: they must be exactly those of the intact file
        assert out == expected[1]


PANIC = """
thread 'rerun-rrd-in' panicked at 'the offset of the new Buffer cannot exceed the existing length: slice offset=1193'
arrow-buffer-58.3.0/src/buffer/immutable.rs:299
stack backtrace:
   0: std::panicking::begin_panic
"""


@pytest.mark.parametrize("code", [101, 102, -6])
def test_a_recording_whose_decoding_crashes_rerun_is_refused_before_this_process_decodes_it(
        contact_rrd, tmp_path, monkeypatch, capfd, code):
    """Rerun's Arrow reader panics on some damaged offsets, which would abort the process that decodes the file
    (a damaged recording read in-process ended with SIGABRT, now and then, in the damaged-file test above): the
    file is decoded first in a process of its own, ``rerun rrd verify``, and refused with one line when that
    process crashes (a panic's exit status, or a signal), without this process decoding it."""
    import pipeline.recording.replay as replay_module

    verifier = tmp_path / "rerun"  # a panic's message and exit status, or an abort without a word
    verifier.write_text(f"#!/bin/sh\nkill -{-code} $$\n" if code < 0 else f"#!/bin/sh\ncat >&2 <<'EOF'{PANIC}EOF\nexit {code}\n")
    verifier.chmod(0o755)
    monkeypatch.setattr(replay_module, "rerun_binary", lambda: str(verifier))

    def no_server(*args, **kwargs):
        raise AssertionError("the recording was decoded in this process")

    monkeypatch.setattr(replay_module.rr.server, "Server", no_server)
    assert main([str(contact_rrd)]) == 2
    err = capfd.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"replay: {contact_rrd}: damaged recording: Rerun's decoder crashes")
    assert ("(the offset of the new Buffer cannot exceed the existing length" if code > 0 else "(killed by SIGABRT)") in err


def test_rerun_s_own_log_lines_stay_off_the_one_line(contact_rrd, monkeypatch, capfd):
    """Rerun's server logs an ERROR of several lines to file descriptor 2 on some damaged files."""
    import pipeline.recording.replay

    def noisy(path):
        os.write(2, b"ERROR re_datafusion::segment_table: GetSegmentTableSchema failed\n- trace-id: abba\n")
        raise RecordingError(f"{path}: unreadable recording: GetSegmentTableSchema failed")

    monkeypatch.setattr(pipeline.recording.replay, "read", noisy)
    assert main([str(contact_rrd)]) == 2
    captured = capfd.readouterr()
    assert captured.out == "" and captured.err.count("\n") == 1 and captured.err.startswith("replay: ")


def test_a_damaged_number_never_passes(contact_rrd, contact_run, tmp_path, capsys):
    data = contact_rrd.read_bytes()
    value = max(r.E_before for r in contact_run.records)
    at = data.find(struct.pack("<d", value))  # the stored float64 of one value of a series
    assert at > 0
    bad = damaged(contact_rrd, tmp_path / "bad.rrd", at, struct.pack("<d", 5e-306))
    assert main([str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "damaged" in err
    with pytest.raises(RecordingError):
        metrics_table(bad)


def test_recording_of_another_program_is_refused(tmp_path, capsys):
    import numpy as np
    import rerun as rr

    path = tmp_path / "other.rrd"
    stream = rr.RecordingStream(application_id="another_program")
    stream.save(path)
    stream.send_columns("/series/plot/E_before", indexes=[rr.TimeColumn("step", sequence=np.arange(5))],
                        columns=rr.Scalars.columns(scalars=np.linspace(0, 1, 5)))
    stream.flush()
    stream.disconnect()
    assert main([str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not a stemgrowth recording" in err


def test_the_reading_server_listens_on_localhost_only(contact_rrd):
    import psutil

    from pipeline.recording.replay import dataset

    with dataset(contact_rrd):
        listening = {c.laddr.ip for c in psutil.Process().net_connections(kind="inet") if c.status == psutil.CONN_LISTEN}
    assert listening == {"127.0.0.1"}
