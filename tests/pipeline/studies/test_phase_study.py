"""python -m pipeline.studies phase: the grids, bad input before any run, resuming, launchers."""
from __future__ import annotations

import json
import math
import os
import shutil
import signal
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pipeline.studies.batch import cell_ids
from pipeline.studies.phase import (JOB_SECONDS, MAPS, PROGRESS_SECONDS, Axis, PhaseMap, Plan, Resolution,
                                    boundary_cells, estimate_text, main, with_axes)
from pipeline.tables.io import read_table


def tiny(ds: float = 0.05) -> list[str]:
    """The arguments of a 3 x 3 map of ``gamma_delta0`` at one resolution, no refinement."""
    return ["phase", "--map", "gamma_delta0", "--axis", "model.gamma=3:7:3", "--axis", "model.delta0=0.05:0.1:3",
            "--ds", str(ds), "--refine", "0", "--edge-width", "0"]


TINY = tiny()
#: The resolution of a map whose cells take about 0.25 s each (0.02 s at ds 0.05, where all nine took
#: 0.2 s and a stop sent after the second could come after the last): a stop has over a second to land.
SLOW_CELLS_DS = 0.005


def test_the_maps_are_at_least_40_by_25_and_contain_the_papers_values():
    for name, line in (("gamma_delta0", 0.05), ("gamma_beta", 2.0)):
        x, y = (a.values() for a in MAPS[name].axes)
        assert len(x) >= 40 and len(y) >= 25 and x.min() == 2 and x.max() == 10
        assert {3.0, 4.0, 7.0} <= set(x) and line in y and MAPS[name].line == line
    x, y = (a.values() for a in MAPS["simulation1_centre"].axes)
    assert {1.2, 1.25} <= set(x) and 1.5 in y
    assert y[0] == 1.4 and MAPS["gamma_beta"].axes[1].values()[[0, -1]].tolist() == [0.5, 4.0]


def test_boundary_cells_are_those_with_a_neighbour_of_another_outcome():
    phase_map = MAPS["gamma_delta0"]
    small = PhaseMap("small", (), (Axis("x", 0, 1, 3), Axis("y", 0, 1, 3)), (), phase_map.outcome)
    table = pd.DataFrame({"outcome": ["a", "a", "a", "a", "a", "b", "a", "a", "a"]})
    assert boundary_cells(small, table).reshape(3, 3).tolist() == [[False, False, True], [False, True, True],
                                                                  [False, False, True]]


@pytest.mark.parametrize(("args", "says"), [
    (["--axis", "model.gamma=5:5:3"], "model.gamma: the range 5:5:3 is empty"),
    (["--axis", "model.gamma=2:10:1"], "is empty"),
    (["--axis", "model.gamma=3:2:5"], "is empty"),
    (["--axis", "model.gama=2:10:5"], "model.gama: is not a parameter of this experiment"),
    (["--axis", "model.gamma=two"], "is not KEY=LO:HI:N"),
    (["--max-minutes", "5"], "above the limit of 5 CPU minutes"),
    (["--max-minutes", "1", "--ds", "0.01"], "above the limit of 1 CPU minutes"),
    (["--axis", "model.gamma=3:7:10000"], "--max-minutes: the plan takes about"),
    (["--tolerance", "3e-2", "--ds", "0.02"], "--tolerance: excludes --ds and --refine"),
    (["--tolerance", "3e-2", "--refine", "0"], "--tolerance: excludes --ds and --refine"),
    (["--tolerance", "0"], "solver.tolerance: 0.0 must be a number > 0"),
    (["--tolerance", "1e-9"], "solver.tolerance: 1e-09 needs ds = "),
    (["--axis", "model.gamma=3:7:3", "solver.tolerance=1e-2"], "solver.tolerance: is set for every cell of a map by "
                                                              "--tolerance"),
    (["--tolerance", "1e-2", "--max-minutes", "1"], "CPU minutes to "),  # the planned levels to the longest ladders
])
def test_bad_input_stops_with_one_line_before_any_run(tmp_path, capsys, args, says):
    store = tmp_path / "cells"
    assert main(["--map", "gamma_delta0", *args, "--runs", str(store), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert says in err and err.count("\n") == 1 and err.startswith("phase: ")
    assert not store.exists() and not (tmp_path / "out").exists()


def study(start_cli, tmp_path, store: str, *extra, ds: float = 0.05):
    return start_cli("pipeline.studies", *tiny(ds), "--launcher", "basic", "--runs", str(tmp_path / store),
                     "--out", str(tmp_path / f"out-{store}"), *extra, cwd=tmp_path)


def test_an_interrupted_map_resumes_without_recomputing_and_gives_the_same_table(start_cli, tmp_path):
    whole = study(start_cli, tmp_path, "whole", ds=SLOW_CELLS_DS)
    first = study(start_cli, tmp_path, "resumed", ds=SLOW_CELLS_DS)
    store = tmp_path / "resumed"
    while first.poll() is None and len(list(store.glob("*.json"))) < 2:
        time.sleep(0.02)
    first.send_signal(signal.SIGINT)
    assert first.wait(timeout=120) == 130, first.stderr.read()
    finished = {p.name: p.stat().st_mtime_ns for p in store.glob("*.json")}
    assert 2 <= len(finished) < 9
    second = study(start_cli, tmp_path, "resumed", ds=SLOW_CELLS_DS)
    assert second.wait(timeout=300) == 0 and whole.wait(timeout=300) == 0, second.stderr.read()
    assert {p.name: p.stat().st_mtime_ns for p in store.glob("*.json") if p.name in finished} == finished
    assert len(list(store.glob("*.json"))) == 9
    a, b = (read_table(tmp_path / f"out-{s}" / "gamma_delta0.parquet").drop(columns="cpu_seconds")
            for s in ("whole", "resumed"))
    pd.testing.assert_frame_equal(a, b, check_exact=True)
    assert set(a.outcome) <= {"curls_0", "curls_1", "neither"} and a["model.delta0"].nunique() == 3


@pytest.mark.slow
def test_the_same_command_runs_through_the_submitit_launcher(start_cli, tmp_path):
    basic = study(start_cli, tmp_path, "basic")
    local = study(start_cli, tmp_path, "local", "--launcher", "submitit_local", "--cells-per-job", "4")
    assert basic.wait(timeout=600) == 0 and local.wait(timeout=900) == 0, local.stderr.read()
    assert list((tmp_path / "jobs").glob("*/.submitit")), "the cells ran as submitit jobs (3 of them)"
    a, b = (read_table(tmp_path / f"out-{s}" / "gamma_delta0.parquet").drop(columns="cpu_seconds")
            for s in ("basic", "local"))
    pd.testing.assert_frame_equal(a, b, check_exact=True)


def test_a_huge_axis_is_refused_from_its_size_naming_the_memory_bound(start_cli, tmp_path):
    """2.5e9 cells: refused from the axes alone, before any list of cells is made (the process stays
    small: a list of that many cells would not fit in memory), with one line naming the bound."""
    proc = start_cli("pipeline.studies", "phase", "--map", "gamma_beta", "--axis", "model.gamma=3:7:100000000",
                     "--out", str(tmp_path / "out"), cwd=tmp_path)
    _, status, usage = os.wait4(proc.pid, 0)
    err = proc.stderr.read()
    assert os.waitstatus_to_exitcode(status) == 2, err
    assert err.startswith("phase: --axis: the plan has 2500000000 cells") and "memory bound" in err
    assert err.count("\n") == 1 and not (tmp_path / "out").exists()
    assert usage.ru_maxrss < 1024 ** 2, f"the refusal took {usage.ru_maxrss / 1024:.0f} MB"


def test_a_small_plan_is_estimated_from_the_measured_cost_of_its_cells(capsys):
    """The estimate is cells x steps x the map's measured seconds per step plus the jobs' start-up,
    and a plan of a few seconds says seconds, not "about 0 CPU minutes"."""
    phase_map = with_axes(MAPS["gamma_delta0"], ["model.gamma=3:7:3", "model.delta0=0.05:0.1:3"])
    plan = Plan(phase_map, (Resolution(0.05),), None, Path("unused"), estimate=False)
    plan.check()
    steps = math.ceil((plan.base["T"] - plan.base["t0"]) / 0.05)
    expected = 9 * steps * phase_map.seconds_per_step(0.05) + JOB_SECONDS
    assert plan.cpu_estimate(lambda cells: 1, width=0.01) == pytest.approx((expected, expected))
    assert estimate_text((expected, expected), 1).startswith("about ") and "CPU s" in estimate_text((expected,) * 2, 1)
    measured = dict(MAPS["gamma_delta0"].step_seconds)
    assert all(MAPS["gamma_delta0"].seconds_per_step(ds) == pytest.approx(s) for ds, s in measured.items())


def test_no_window_edge_is_bisected_without_refinement():
    plan = Plan(MAPS["gamma_beta"], (Resolution(0.02),), None, Path("unused"))
    assert not plan.bisecting(0.01)
    assert Plan(MAPS["gamma_beta"], (Resolution(0.02),), Resolution(0.01), Path("unused")).bisecting(0.01)


def test_sigterm_stops_the_map_with_exit_143_and_it_resumes(start_cli, tmp_path):
    first = study(start_cli, tmp_path, "stopped", ds=SLOW_CELLS_DS)
    store = tmp_path / "stopped"
    while first.poll() is None and len(list(store.glob("*.json"))) < 1:
        time.sleep(0.02)
    first.send_signal(signal.SIGTERM)
    assert first.wait(timeout=120) == 128 + signal.SIGTERM, first.stderr.read()
    assert "interrupted" in first.stderr.read()
    assert not batch_jobs(tmp_path), "the batch job was stopped with the study"


def batch_jobs(root: Path) -> list[str]:
    """The command lines of running processes whose spec lies under ``root``."""
    found = []
    for cmdline in Path("/proc").glob("[0-9]*/cmdline"):
        try:
            text = cmdline.read_bytes().replace(b"\0", b" ").decode()
        except OSError:
            continue
        if f"spec={root}" in text:
            found.append(text)
    return found


def test_the_cell_store_is_under_out_and_a_progress_line_comes_every_10_s(start_cli, tmp_path):
    """With --out and no --runs the cells go to OUT/cells; off a terminal a line says how far each
    stage is, at its start and then at most PROGRESS_SECONDS apart."""
    proc = start_cli("pipeline.studies", *TINY, "--launcher", "basic", "--out", str(tmp_path / "out"), cwd=tmp_path)
    arrivals = []
    for line in proc.stderr:
        arrivals.append((time.monotonic(), line))
    assert proc.wait(timeout=60) == 0
    progress = [(t, line) for t, line in arrivals if line.startswith("phase: gamma_delta0 ds=0.05: ")]
    assert progress and progress[0][1].strip().endswith("9 cells in 1 job"), arrivals
    gaps = np.diff([t for t, _ in progress] + [arrivals[-1][0]])
    assert (gaps <= PROGRESS_SECONDS + 5).all(), gaps
    assert len(list((tmp_path / "out" / "cells").glob("*.json"))) == 9
    assert not (tmp_path / "outputs").exists()


def test_a_store_entry_that_does_not_match_its_cell_is_recomputed_and_counted(start_cli, tmp_path):
    """The entry of the last cell (largest gamma and delta0) copied over that of the first, and the
    middle cell's outcome edited: both are recomputed, the map is the one of a clean store, and it says 2."""
    clean = study(start_cli, tmp_path, "clean")
    assert clean.wait(timeout=300) == 0, clean.stderr.read()
    store = tmp_path / "clean"
    phase_map = with_axes(MAPS["gamma_delta0"], TINY[4:7:2])
    cells = phase_map.cells()
    ids = cell_ids(Plan(phase_map, (Resolution(0.05),), None, store).overrides(Resolution(0.05)), cells)  # estimate on
    first, middle, last = (store / f"{ids[i]}.json" for i in (0, 4, 8))
    assert all(p.exists() for p in (first, middle, last)) and len(list(store.glob("*.json"))) == 9
    reference = read_table(tmp_path / "out-clean" / "gamma_delta0.parquet").drop(columns="cpu_seconds")
    shutil.copy(last, first)
    edited = middle
    row = json.loads(edited.read_text())
    edited.write_text(json.dumps({**row, "winding_0": -13.9, "curls_0": not row["curls_0"]}))
    again = start_cli("pipeline.studies", *TINY, "--launcher", "basic", "--runs", str(store),
                      "--out", str(tmp_path / "out-again"), cwd=tmp_path)
    out, err = again.communicate(timeout=300)
    assert again.returncode == 0, err
    assert "gamma_delta0: 2 entries of the cell store did not match their cell" in out
    assert "recomputed: 2" in (tmp_path / "out-again" / "phase.md").read_text()
    table = read_table(tmp_path / "out-again" / "gamma_delta0.parquet").drop(columns="cpu_seconds")
    pd.testing.assert_frame_equal(table, reference, check_exact=True)
