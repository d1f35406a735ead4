"""The steps of a run as blocks of columns (``Simulation.blocks()``, :class:`stemsolver.StepBlock`): what they
hold is what the records of the same steps hold, number for number, and the blocks are those the run makes."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from stemsolver import Simulation, SolverOptions, StepBlock, simulate
from stemsolver.problem.paper import simulation2
from stemsolver.run.metrics import METRICS
from stemsolver.run.records import divided, joined

INTEGER = {metric.name for metric in METRICS if metric.integer} | {"step"}


def pair(dim: int, **options):
    """Two simulations of one contact scene (Simulation 2 with clinging), to run side by side."""
    scene, model = simulation2(7.0, dim=dim)
    return [Simulation(scene, model, SolverOptions(ds=0.05, T=2.0, **options)) for _ in range(2)]


@pytest.mark.parametrize("dim", [2, 3])
def test_a_block_s_columns_are_its_records_rows_and_its_records_those_steps_gives(dim):
    """Each block's ``columns()`` is the ``scalars()`` of its records, bit for bit and typed alike (int64 for a
    count and the step, else float64), and its records are those ``steps()`` yields for the same steps."""
    by_blocks, by_records = pair(dim)
    blocks, records = list(by_blocks.blocks()), list(by_records.steps())
    assert [len(b) for b in blocks] == [1] + [16] * ((len(records) - 2) // 16) + [(len(records) - 2) % 16 + 1]
    assert np.concatenate([b.step for b in blocks]).tolist() == [r.step for r in records]
    assert blocks[-1].record(-1).P.shape[1] == dim and any(b.contacts.max() > 0 for b in blocks)
    rows = iter(records)
    for block in blocks:
        columns = block.columns()
        for i, record in enumerate(block.records()):
            same = next(rows)
            row = record.scalars()
            assert list(row) == list(columns)
            for name, value in row.items():
                assert columns[name].dtype == (np.int64 if name in INTEGER else np.float64), name
                assert columns[name][i] == value, name
                assert type(value) is (int if name in INTEGER else float), name
                if not name.startswith("seconds"):
                    assert same.scalars()[name] == value, name
            for field in ("P", "chi", "mu", "omega"):
                np.testing.assert_array_equal(getattr(record, field), getattr(same, field))
            assert record == block.record(i) and type(record.step) is type(record.pushout_iterations) is int
            assert all(type(value) is float for value in (record.t, record.E_before, record.length, *record.seconds.values()))


def test_the_run_s_frame_is_its_records_rows_and_a_block_of_records_gives_them_back():
    """``Run.frame()`` (the blocks' columns, joined) is the frame of the records' rows, NaN where step 0 has no
    time; ``StepBlock.of(records)`` holds those records, and ``head`` the first of them."""
    scene, model = simulation2(7.0)
    run = simulate(scene, model, SolverOptions(ds=0.05, T=2.0))
    rows = pd.DataFrame([record.scalars() for record in run.records]).set_index("step")
    pd.testing.assert_frame_equal(run.frame(), rows)
    block = StepBlock.of(run.records[1:6])
    assert [r.scalars() for r in block.records()] == [r.scalars() for r in run.records[1:6]]
    assert [r.scalars() for r in block.head(2).records()] == [r.scalars() for r in run.records[1:3]]
    assert StepBlock.of(run.records[:1]).columns().keys() == run.records[0].scalars().keys()


def test_columns_divided_and_joined_give_back_their_rows():
    """``divided`` cuts consecutive parts after a row count, whatever the parts' sizes; ``joined`` puts them back
    together, NaN where a part lacks a column."""
    parts = [{"a": np.arange(3.0), "b": np.ones(3)}, {"a": np.arange(3.0, 5.0)}, {"a": np.arange(5.0, 9.0), "b": np.zeros(4)}]
    for rows in range(10):
        head, tail = divided(parts, rows)
        assert sum(len(p["a"]) for p in head) == min(rows, 9)
        np.testing.assert_array_equal(joined(head + tail)["a"], np.arange(9.0))
        np.testing.assert_array_equal(joined(head + tail)["b"], [1, 1, 1, np.nan, np.nan, 0, 0, 0, 0])
