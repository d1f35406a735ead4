"""Faults met by a cluster job or a new user, each on a real child process of ``python -m pipeline``:
signals, a kill, a full disk (a real file-size limit), a sweep stopped, unsafe or mistyped overrides,
run directories that would mix.  The runs of the module are started together and awaited together."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from pipeline.tables.aggregate import aggregate
from pipeline.run.signals import exit_code
from pipeline.tables.io import FLUSH_ROWS, read_json, read_table

from tests.conftest import CLI_ENV, file_size_limit

def poll(ready, timeout: float = 120, every: float = 0.05) -> None:
    """Wait until ``ready()`` is true; fail after ``timeout`` seconds."""
    end = time.monotonic() + timeout
    while not ready():
        assert time.monotonic() < end, "timed out waiting"
        time.sleep(every)


SCENE = ("+experiment=two_obstacles", "solver.ds=0.005")
#: 5980 steps, 1.7 s of steps on the 2-core machine: a signal sent after the first flushes (200 rows each) lands
#: with over a second to spare (at T 12 the 1780 steps took 0.3 s, within a loaded machine's delay).
LONG = (*SCENE, "solver.T=30")


def wait(proc: subprocess.Popen, timeout: float = 300) -> tuple[int, str, str]:
    out, err = proc.communicate(timeout=timeout)
    return proc.returncode, out, err


def strict_json(path: Path) -> dict:
    """``path`` parsed by a strict parser: NaN and Infinity are not JSON."""
    def refuse(token):
        raise ValueError(f"{path}: {token} is not JSON")
    return json.loads(path.read_text(), parse_constant=refuse)


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGHUP, signal.SIGINT], ids=lambda s: s.name)
def test_a_stop_signal_leaves_partial_tables_a_closed_recording_and_a_summary_naming_it(
        signum, start_cli, verify_recording, tmp_path):
    run = tmp_path / "run"
    proc = start_cli("pipeline", *LONG, f"hydra.run.dir={run}", cwd=tmp_path)
    poll(lambda: (run / "metrics.partial.csv").exists() or proc.poll() is not None)  # FLUSH_ROWS steps made
    proc.send_signal(signum)
    code, _, err = wait(proc)
    assert code == 128 + signum, err
    summary = strict_json(run / "summary.json")
    assert summary["status"] == "interrupted" and summary["signal"] == signum.name
    assert summary["message"].startswith(f"interrupted by {signum.name} after step ")
    assert err.strip().splitlines() == [f"interrupted: {summary['message']}"]
    metrics = read_table(run / "metrics.parquet")
    assert FLUSH_ROWS <= len(metrics) == summary["steps"] + 1 < 5980
    pd.testing.assert_frame_equal(read_table(run / "metrics.csv"), metrics, check_exact=True)
    assert not (run / "metrics.partial.csv").exists() and not list(run.glob(".*.tmp"))
    verify_recording(run / "recording.rrd")


def test_a_killed_run_keeps_its_steps_up_to_the_last_flush(start_cli, tmp_path):
    run = tmp_path / "run"
    proc = start_cli("pipeline", *LONG, "recording=off", f"hydra.run.dir={run}", cwd=tmp_path)
    partial = run / "metrics.partial.csv"
    poll(lambda: partial.exists() and partial.read_bytes().count(b"\n") > 2 * FLUSH_ROWS)  # two whole flushes
    proc.kill()
    wait(proc)
    kept = read_table(partial)  # the whole rows: the kill may have torn the flush it came in
    assert len(kept) >= 2 * FLUSH_ROWS and list(kept["step"]) == list(range(len(kept)))
    assert not kept.iloc[1:].isna().any().any()  # every field of every step after the first (no seconds)
    assert not (run / "summary.json").exists()
    assert aggregate(tmp_path)["status"].tolist() == ["missing"]


def test_a_recording_that_cannot_be_written_keeps_the_tables_and_the_summary(tmp_path):
    run = tmp_path / "run"
    proc = subprocess.run([sys.executable, "-m", "pipeline", "+experiment=two_obstacles", "solver.ds=0.02",
                           f"hydra.run.dir={run}"], cwd=tmp_path, env={**os.environ, "CI": "1"}, text=True,
                          capture_output=True, preexec_fn=file_size_limit(200_000), timeout=300)
    summary = strict_json(run / "summary.json")
    assert (run / "recording.rrd").stat().st_size >= 200_000, "the limit must have been hit"
    assert summary["status"] == "completed" and "recording.rrd" in summary["output_errors"]
    assert proc.returncode == exit_code(summary) == 1
    assert "recording.rrd" in proc.stderr.strip().splitlines()[-1]
    metrics = read_table(run / "metrics.parquet")
    assert len(metrics) == summary["steps"] + 1 == 446
    pd.testing.assert_frame_equal(read_table(run / "metrics.csv"), metrics, check_exact=True)


def test_one_signal_stops_a_sweep_and_its_table_marks_the_jobs_not_run(start_cli, tmp_path):
    sweep = tmp_path / "sweep"
    proc = start_cli("pipeline", "-m", *SCENE, "recording=off", "solver.T=2,30,30,30", f"hydra.sweep.dir={sweep}",
                     cwd=tmp_path)
    partial = sweep / "1" / "metrics.partial.csv"  # run 1 has made FLUSH_ROWS of its 5980 steps
    poll(lambda: partial.exists() or proc.poll() is not None)
    proc.send_signal(signal.SIGTERM)
    code, _, err = wait(proc)
    assert code == 128 + signal.SIGTERM
    assert err.strip().splitlines()[-1].startswith("sweep: stopped by SIGTERM: 1 of 4 runs finished")
    table = read_table(sweep / "runs.csv")
    assert list(table["run"]) == [0, 1, 2, 3]
    assert list(table["status"]) == ["completed", "interrupted", "not_started", "not_started"]
    assert list(table["solver.T"].iloc[:2]) == [2.0, 30.0]
    assert table["overrides"].iloc[3].endswith("solver.T=30")
    assert not (sweep / "2").exists()




def test_a_signal_held_through_a_step_then_raised_drops_its_copies_while_the_run_writes_its_outputs():
    """Ctrl-C reaches a sweep's job twice, from the terminal and passed on by the sweep.  The first, held while a
    step goes to the outputs, is raised by the run's :class:`Stop`; the copy arriving while the run catches it
    and writes its outputs is dropped, not raised out of the run (which made the launcher kill every job)."""
    from pipeline.run.signals import Interrupted, held_signals, stop_on_signals

    with stop_on_signals() as stop:
        with pytest.raises(Interrupted) as first:
            with held_signals() as held:
                os.kill(os.getpid(), signal.SIGINT)
                poll(lambda: held, timeout=30)
            stop.now(held[0])
        os.kill(os.getpid(), signal.SIGINT)  # the copy: a handler that raised would fail this test here
        time.sleep(0.05)
    assert first.value.signal == "SIGINT" and stop.taken == [signal.SIGINT]


def test_a_signal_pending_when_a_run_opens_its_stop_block_is_raised_inside_it_not_as_it_opens():
    """A sweep's job has the stop signals blocked until its run takes them (:class:`SignalThread`), so one sent
    meanwhile is pending.  It must not go off as the run's block opens, before any ``try`` of the run (the job
    then failed with a traceback), but when the run asks for it, inside its ``try``."""
    import threading

    from pipeline.run.signals import Interrupted, stop_on_signals

    mask = signal.pthread_sigmask(signal.SIG_BLOCK, [signal.SIGTERM])
    try:
        signal.pthread_kill(threading.main_thread().ident, signal.SIGTERM)  # to this thread, where it is blocked
        assert signal.SIGTERM in signal.sigpending()
        with stop_on_signals() as stop:
            assert stop.pending == [signal.SIGTERM]
            with pytest.raises(Interrupted) as raised:
                stop.raise_pending()
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, mask)
    assert raised.value.signal == "SIGTERM" and stop.taken == [signal.SIGTERM]
    assert signal.SIGTERM not in signal.sigpending()


def test_a_signal_thread_takes_the_stop_signals_and_the_processes_it_starts_have_them_blocked():
    """A real SIGTERM to this process goes to ``on_stop``, not to the main thread; a process started meanwhile
    (a launcher's worker) starts with the stop signals blocked; afterwards the handlers are as before."""
    from pipeline.run.signals import STOP_SIGNALS, SignalThread

    taken: list[int] = []
    before = signal.getsignal(signal.SIGTERM)
    thread = SignalThread(taken.append, grace=600)
    thread.start()
    try:
        child = subprocess.run([sys.executable, "-c", "import signal; print(*map(int, signal.pthread_sigmask("
                                "signal.SIG_BLOCK, [])))"], capture_output=True, text=True, timeout=60)
        os.kill(os.getpid(), signal.SIGTERM)
        poll(lambda: taken, timeout=30)
    finally:
        thread.stop()
    assert taken == [signal.SIGTERM] and thread.caught == [signal.SIGTERM]
    assert set(STOP_SIGNALS) <= {int(n) for n in child.stdout.split()}, child.stdout
    assert signal.getsignal(signal.SIGTERM) is before
    assert not set(STOP_SIGNALS) & signal.pthread_sigmask(signal.SIG_BLOCK, [])


PARALLEL = [  # launcher, its options, the signal, whether it goes to the process group (Ctrl-C) or the sweep alone
    pytest.param("joblib", ("hydra.launcher.n_jobs=2",), signal.SIGTERM, False, id="joblib-SIGTERM"),
    pytest.param("joblib", ("hydra.launcher.n_jobs=2",), signal.SIGINT, True, id="joblib-ctrl-c"),
    pytest.param("submitit_local", (), signal.SIGTERM, False, id="submitit_local-SIGTERM", marks=pytest.mark.slow),
    pytest.param("submitit_local", (), signal.SIGINT, True, id="submitit_local-ctrl-c", marks=pytest.mark.slow),
]


@pytest.mark.parametrize("launcher, options, signum, to_group", PARALLEL)
def test_a_parallel_sweep_stopped_keeps_each_running_job_interrupted_with_its_outputs(
        launcher, options, signum, to_group, verify_recording, tmp_path):
    """As in a serial sweep: the jobs running when the signal comes end ``interrupted`` with their tables and a
    readable recording, the jobs not started have no folder, the table says so and the exit is 128 + n.  The runs
    are long (T 30, ~5980 steps) against the stagger of their starts, so that none ends before the signal."""
    sweep = tmp_path / "sweep"
    proc = subprocess.Popen([sys.executable, "-m", "pipeline", "-m", f"hydra/launcher={launcher}", *options, *SCENE,
                             "solver.T=30,30,30,30", f"hydra.sweep.dir={sweep}"], cwd=tmp_path,
                            env={**os.environ, "CI": "1"}, text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            start_new_session=True)  # a process group of its own, as a terminal's command has
    partials = [sweep / job / "metrics.partial.csv" for job in ("0", "1")]  # FLUSH_ROWS of their steps made
    poll(lambda: all(p.exists() for p in partials) or proc.poll() is not None)
    os.killpg(proc.pid, signum) if to_group else proc.send_signal(signum)
    code, _, err = wait(proc)
    assert code == 128 + signum, err
    assert "Traceback" not in err and "leaked" not in err, err
    assert err.strip().splitlines()[-1].startswith(f"sweep: stopped by {signum.name}: 0 of 4 runs finished")
    table = read_table(sweep / "runs.csv")
    assert list(table["run"]) == [0, 1, 2, 3]
    assert list(table["status"].iloc[:2]) == ["interrupted", "interrupted"]
    for job, status in zip(table["run"], table["status"]):
        run = sweep / str(job)
        if status == "not_started":
            assert not run.exists(), "a job that did not run leaves no folder"
            continue
        assert status == "interrupted"
        summary = strict_json(run / "summary.json")
        assert summary["signal"] == signum.name and summary["message"].startswith(f"interrupted by {signum.name}")
        assert not (run / "metrics.partial.csv").exists() and not list(run.glob(".*.tmp"))
        if job >= 2 and summary.get("t_end") is None:  # a job started last (submitit_local), stopped in its set-up
            assert summary["steps"] == 0 and not (run / "metrics.parquet").exists()
            continue
        metrics = read_table(run / "metrics.parquet")
        assert len(metrics) == summary["steps"] + 1 and summary["t_end"] < 30  # stopped before its end
        assert job >= 2 or len(metrics) >= FLUSH_ROWS
        pd.testing.assert_frame_equal(read_table(run / "metrics.csv"), metrics, check_exact=True)
        verify_recording(run / "recording.rrd")
    if launcher == "joblib":  # two workers, both busy: the two jobs queued do not start
        assert list(table["status"].iloc[2:]) == ["not_started", "not_started"]
    assert not list(sweep.glob(".sweep-stopped"))



def test_a_table_written_again_takes_away_the_temporaries_of_a_killed_writer_not_of_a_live_one(tmp_path):
    """A writer killed outright (SIGKILL) while it writes a table leaves its ``.runs.parquet.<pid>.tmp``; the
    next process that writes the same table removes it, and keeps the temporary of a writer still alive."""
    from pipeline.tables.io import write_table

    killed = subprocess.Popen([sys.executable, "-c", (
        "import os, signal, sys; from pathlib import Path; import pandas as pd\n"
        "from pipeline.tables.io import write_table\n"
        "def killed_midway(table, path, **options):\n"
        "    Path(path).write_bytes(b'PAR1 half a table'); os.kill(os.getpid(), signal.SIGKILL)\n"
        "pd.DataFrame.to_parquet = killed_midway\n"
        "write_table(pd.DataFrame({'run': [0]}), Path(sys.argv[1]) / 'runs')"), str(tmp_path)],
        stderr=subprocess.PIPE, text=True)
    assert wait(killed)[0] == -signal.SIGKILL
    stale = tmp_path / f".runs.parquet.{killed.pid}.tmp"
    assert stale.exists() and stale.stat().st_size > 0
    with subprocess.Popen(["sleep", "600"]) as live:
        working = tmp_path / f".runs.parquet.{live.pid}.tmp"
        working.write_bytes(b"a writer at work")
        try:
            write_table(pd.DataFrame({"run": [0, 1]}), tmp_path / "runs")
        finally:
            live.kill()
    assert not stale.exists() and working.exists()
    assert list(read_table(tmp_path / "runs.parquet")["run"]) == [0, 1]


def test_a_batch_job_killed_in_a_cell_leaves_nothing_after_the_next_job_on_its_store(tmp_path):
    """A batch job SIGKILLed mid-cell leaves its scratch run (the claimed run folder of the cell, which writes
    no metrics table) in the store; the next job on the store takes it away, and keeps the scratch of a job
    still alive."""
    from pipeline.studies.batch import run_cells

    store = tmp_path / "store"
    spec = tmp_path / "spec.json"
    spec.write_text(json.dumps({"overrides": list(LONG), "cells": [{"id": "long", "values": {"model.gamma": 4.0}}],
                                "store": str(store)}))
    proc = subprocess.Popen([sys.executable, "-m", "pipeline.studies.batch", f"spec={spec}",
                             f"hydra.run.dir={tmp_path / 'job'}"], cwd=tmp_path, env={**os.environ, "CI": "1"},
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    poll(lambda: list(store.glob(".run-*/run/.run-claim")) or proc.poll() is not None)  # the cell is running
    proc.kill()
    wait(proc)
    [scratch] = store.glob(f".run-{proc.pid}-*")
    assert list(scratch.glob("run/.run-claim")) and not list(store.glob("*.json"))
    with subprocess.Popen(["sleep", "600"]) as live:
        working = store / f".run-{live.pid}-x"
        working.mkdir()
        try:
            assert run_cells(["+experiment=two_obstacles", "solver.ds=0.05", "solver.T=1"],
                             [{"id": "short", "values": {"model.gamma": 3.0}}], store) == 1
        finally:
            live.kill()
    assert not scratch.exists() and working.exists()
    assert sorted(p.name for p in store.iterdir()) == [working.name, "short.json"]


REFUSED = {  # case: (arguments, what the one line must name)
    "typo with +, in a sweep": (("-m", "+experiment=two_obstacles", "+model.gama=3,4"), "model.gama"),
    "typo without +": (("+experiment=two_obstacles", "model.gama=4"), "model.gama"),
    "a _target_ in a group": (("+scene._target_=os.system",), "scene._target_"),
    "a callback calling Python": (("+hydra.callbacks.x._target_=builtins.open", "+hydra.callbacks.x._args_=[FILE,w]"),
                                  "hydra.callbacks.x._target_"),
    "tables into the current directory": (("output_dir=.",), "output_dir"),
    "log out of the run dir": (("hydra.job.name=../../x",), "hydra.job.name"),
    "interpolation to itself": (("solver.T=${solver.T}",), "solver.T"),
    "unset environment variable": (("solver.T=${oc.env:STEMGROWTH_NOPE}",), "solver.T"),
    # a sweep is composed before Hydra starts (pipeline.config.checks.composed_as_given)
    "interpolation to itself, in a sweep": (("-m", "solver.T=${solver.T},2"), "solver.T"),
    "the check removed": (("~hydra.callbacks.check", "solver.T=${solver.T}"), "hydra.callbacks.check"),
    # a value the model refuses (its own validation), before the run directory is made
    "gamma on a tree stem": (("model.gamma=5", "solver.ds=0.05"), "model.gamma"),
}


@pytest.fixture(scope="module")
def refused(start_cli, tmp_path_factory):
    root = tmp_path_factory.mktemp("refused")
    procs = {case: start_cli("pipeline", *args, f"hydra.run.dir={root / str(i)}", f"hydra.sweep.dir={root / str(i)}",
                             cwd=root) for i, (case, (args, _)) in enumerate(REFUSED.items())}
    return root, {case: (root / str(i), *wait(proc)) for i, (case, proc) in enumerate(procs.items())}


@pytest.mark.parametrize("case", REFUSED)
def test_a_refused_command_exits_with_one_line_naming_the_key(refused, case):
    root, results = refused
    run, code, out, err = results[case]
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(REFUSED[case][1] + ":"), err
    assert not (root / "FILE").exists() and not (root / "x.log").exists() and not (root / "metrics.csv").exists()
    if case.startswith("typo"):
        assert "model.gamma" in lines[0], "the message names the key that exists"
    assert not run.exists(), "refused before anything is written: no run folder"


def test_runs_started_together_get_their_own_directories_and_a_used_one_is_refused(start_cli, tmp_path):
    args = ("+experiment=free_stem", "solver.ds=0.05", "recording=off")
    procs = [start_cli("pipeline", *args, f"solver.T={T}", cwd=tmp_path) for T in (2, 3)]
    assert [wait(p)[0] for p in procs] == [0, 0]
    runs = sorted((tmp_path / "outputs" / "free_stem").iterdir())
    assert len(runs) == 2
    assert sorted(read_json(r / "summary.json")["solver.T"] for r in runs) == [2.0, 3.0]
    before = {p: p.read_bytes() for p in runs[0].rglob("*") if p.is_file()}
    code, _, err = wait(start_cli("pipeline", *args, f"hydra.run.dir={runs[0]}", cwd=tmp_path))
    assert code == 2 and err.strip().startswith("hydra.run.dir") and "already holds a run" in err
    assert {p: p.read_bytes() for p in runs[0].rglob("*") if p.is_file()} == before, "the old run is untouched"


def test_runs_started_at_once_on_one_run_dir_leave_it_to_exactly_one(start_cli, tmp_path):
    """The run directory is claimed by an exclusive create before Hydra writes ``.hydra``: of four
    runs started together on one folder, one runs and three exit 2 with one line, and the folder
    holds the one run's config, summary and readable tables."""
    run = tmp_path / "shared"
    gammas = (3.0, 4.0, 5.0, 6.0)
    procs = [start_cli("pipeline", "+experiment=two_obstacles", "solver.ds=0.05", "solver.T=1", "recording=off",
                       f"model.gamma={g}", f"hydra.run.dir={run}", cwd=tmp_path) for g in gammas]
    results = [wait(p) for p in procs]
    codes = sorted(code for code, _, _ in results)
    assert codes == [0, 2, 2, 2], [err for _, _, err in results]
    for code, _, err in results:
        if code == 2:
            assert len(err.strip().splitlines()) == 1 and err.startswith("hydra.run.dir") and "already holds a run" in err
    winner = gammas[[code for code, _, _ in results].index(0)]
    summary = read_json(run / "summary.json")
    assert summary["status"] == "completed" and summary["model.gamma"] == winner
    assert f"gamma: {winner}" in (run / ".hydra" / "config.yaml").read_text()
    assert len(read_table(run / "metrics.parquet")) == summary["steps"] + 1


def test_a_run_dir_that_cannot_be_written_is_one_line(start_cli, compose_experiment, tmp_path):
    from pipeline.run.experiment import run_experiment
    from stemsolver import ConfigError

    blocked = tmp_path / "a_file"  # a directory cannot be made where a file is, whoever runs the test
    blocked.write_text("")
    with pytest.raises(ConfigError, match=r"^hydra\.run\.dir: .* cannot be written"):
        run_experiment(compose_experiment(["solver.ds=0.05"], blocked / "run"), [])
    code, _, err = wait(start_cli("pipeline", "solver.ds=0.05", f"hydra.run.dir={blocked / 'run'}", cwd=tmp_path))
    assert code == 2 and len(err.strip().splitlines()) == 1 and "cannot be written" in err


def run_with_file_size_limit(size: int, *args: str, cwd: Path) -> tuple[int, str]:
    """``python -m pipeline ARGS`` whose files stop growing at ``size`` bytes; its exit code and stderr, within
    a bound (a run that hangs on its full disk fails the test)."""
    done = subprocess.run([sys.executable, "-m", "pipeline", *args], cwd=cwd, env=CLI_ENV, text=True,
                          capture_output=True, preexec_fn=file_size_limit(size), timeout=120)
    return done.returncode, done.stderr


@pytest.mark.parametrize("when, args, size", [
    ("at a flush", ("solver.ds=0.01",), 100_000),  # the partial CSV outgrows the limit at its third flush
    ("at the close", ("solver.ds=0.02", "solver.T=3"), 20_000),  # 145 steps: the only flush is the close's
], ids=["flush", "close"])
def test_a_full_disk_under_the_tables_keeps_whole_flushes_and_the_summary_names_them(tmp_path, when, args, size):
    """Issue 23: each output fails in turn; here the metrics table, with a real file-size limit (the recording
    off, so that the table is the largest file).  The partial CSV is cut back to its last whole flush, no
    temporary is left, and the summary and the exit code say which steps the table keeps."""
    run = tmp_path / "run"
    code, err = run_with_file_size_limit(size, "+experiment=two_obstacles", "recording=off", *args,
                                         f"hydra.run.dir={run}", cwd=tmp_path)
    summary = read_json(run / "summary.json")
    assert summary["status"] == "completed" and summary["output_errors"].startswith("metrics: OSError: [Errno 27]")
    assert code == exit_code(summary) == 1
    assert err.strip().splitlines()[-1] == f"completed: an output could not be written ({summary['output_errors']})"
    kept = read_csv_steps(run / "metrics.partial.csv")
    assert len(kept) % FLUSH_ROWS == 0 and kept == list(range(len(kept))) and len(kept) < summary["steps"] + 1
    assert summary["output_errors"].endswith(f"keeps steps 0-{len(kept) - 1}" if kept else "keeps no step")
    assert bool(kept) == (when == "at a flush")
    assert not (run / "metrics.parquet").exists() and not list(run.glob(".*.tmp"))


def read_csv_steps(path: Path) -> list[int]:
    """The steps of a partial metrics table, which must parse as a whole (no row cut short)."""
    if not path.stat().st_size:
        return []
    table = pd.read_csv(path)
    assert not table.isna().all(axis=1).any()
    return table["step"].tolist()


def test_a_summary_that_cannot_be_written_is_named_in_the_row_returned(tmp_path):
    """Issue 23: the summary fails alone.  Under ``python -m pipeline`` a limit that stops it stops Hydra's own
    ``.hydra/hydra.yaml`` first (that case is tests/pipeline/config/test_refusals.py's), so the run goes through
    the compose API, whose only file is the summary (no metrics table, no recording), under a real 1 kB limit."""
    script = (
        "import json, sys\n"
        "from pipeline.config.compose import compose\n"
        "from pipeline.run.experiment import run_experiment\n"
        f"cfg = compose(['+experiment=two_obstacles', 'solver.ds=0.05', 'recording=off'], {str(tmp_path / 'run')!r})\n"
        "row = run_experiment(cfg, metrics=False)\n"
        "print(json.dumps({k: row.get(k) for k in ('status', 'output_errors')}))\n")
    done = subprocess.run([sys.executable, "-c", script], cwd=tmp_path, env=CLI_ENV, text=True, capture_output=True,
                          preexec_fn=file_size_limit(1024), timeout=120)
    assert done.returncode == 0, done.stderr
    row = json.loads(done.stdout.strip().splitlines()[-1])
    assert row["status"] == "completed" and row["output_errors"].startswith("summary.json: OSError: [Errno 27]")
    assert exit_code(row) == 1
    assert "summary.json could not be written" in done.stderr
    assert sorted(p.name for p in (tmp_path / "run").iterdir()) == [".run-claim"]  # no half summary, no temporary
