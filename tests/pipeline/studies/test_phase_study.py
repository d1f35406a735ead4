"""python -m pipeline.studies phase: the grids, bad input before any run, resuming, launchers."""
from __future__ import annotations

import signal
import time

import pandas as pd
import pytest

from pipeline.studies.phase import MAPS, Axis, PhaseMap, boundary_cells, main
from pipeline.tables.io import read_table

TINY = ["phase", "--map", "gamma_delta0", "--axis", "model.gamma=3:7:3", "--axis", "model.delta0=0.05:0.1:3",
        "--ds", "0.05", "--refine", "0", "--tolerance", "0"]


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
    (["--max-minutes", "5"], "CPU minutes (limit 5)"),
    (["--max-minutes", "1", "--ds", "0.01"], "limit 1)"),
])
def test_bad_input_stops_with_one_line_before_any_run(tmp_path, capsys, args, says):
    store = tmp_path / "cells"
    assert main(["--map", "gamma_delta0", *args, "--runs", str(store), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert says in err and err.count("\n") == 1 and err.startswith("phase: ")
    assert not store.exists() and not (tmp_path / "out").exists()


def study(start_cli, tmp_path, store: str, *extra):
    return start_cli("pipeline.studies", *TINY, "--launcher", "basic", "--runs", str(tmp_path / store),
                     "--out", str(tmp_path / f"out-{store}"), *extra, cwd=tmp_path)


def test_an_interrupted_map_resumes_without_recomputing_and_gives_the_same_table(start_cli, tmp_path):
    whole = study(start_cli, tmp_path, "whole")
    first = study(start_cli, tmp_path, "resumed")
    store = tmp_path / "resumed"
    while first.poll() is None and len(list(store.glob("*.json"))) < 2:
        time.sleep(0.02)
    first.send_signal(signal.SIGINT)
    assert first.wait(timeout=120) == 130, first.stderr.read()
    finished = {p.name: p.stat().st_mtime_ns for p in store.glob("*.json")}
    assert 2 <= len(finished) < 9
    second = study(start_cli, tmp_path, "resumed")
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
