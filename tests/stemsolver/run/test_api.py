"""The solver's notebook API: ``Run.frame()``, ``Run.curves()``, ``SolverOptions.keep_every`` and a
stop condition, each against a plain run of the same scene that keeps every record."""
from __future__ import annotations

import numpy as np
import pytest

from stemsolver import ConfigError, SolverOptions, Status, simulate
from stemsolver.problem.paper import simulation2
from stemsolver.run.metrics import METRICS

OPTIONS = dict(ds=0.05, T=3.0, scheme="rotation")


def untimed(frame):
    return frame.drop(columns=frame.filter(like="seconds").columns)


@pytest.fixture(scope="module")
def every_step():
    scene, model = simulation2()
    return simulate(scene, model, SolverOptions(**OPTIONS))


def test_the_frame_holds_the_metrics_of_every_step(every_step):
    frame = every_step.frame()
    records = every_step.records
    assert list(frame.index) == [r.step for r in records] == list(range(every_step.summary.steps + 1))
    assert list(frame.columns) == ["t", *(m.name for m in METRICS if m.name in frame.columns)]
    for record in (records[0], records[len(records) // 2], records[-1]):
        row = {k: v for k, v in record.scalars().items() if k != "step"}
        assert frame.loc[record.step, list(row)].to_dict() == pytest.approx(row, nan_ok=True)
    assert frame["contacts"].max() > 0, "the scene reaches the discs: the frame covers steps with contact"


def test_keep_every_keeps_every_nth_record_and_the_last_and_the_metrics_of_all(every_step):
    scene, model = simulation2()
    sparse = simulate(scene, model, SolverOptions(**OPTIONS, keep_every=7))
    last = every_step.summary.steps
    kept = [r.step for r in sparse.records]
    assert kept == sorted({*range(0, last + 1, 7), last})
    for (t, P), record in zip(sparse.curves(), sparse.records):
        same = every_step.records[record.step]
        assert t == same.t and np.array_equal(P, same.P) and np.array_equal(record.mu, same.mu)
    assert untimed(sparse.frame()).equals(untimed(every_step.frame()))


def test_a_stop_condition_ends_the_run_at_the_first_record_it_holds_for(every_step):
    scene, model = simulation2()
    height = 1.6
    stopped = simulate(scene, model, SolverOptions(**OPTIONS), until=lambda record: record.tip[1] >= height)
    tips = [r.tip[1] for r in every_step.records]
    first = next(i for i, y in enumerate(tips) if y >= height)
    assert 0 < first < every_step.summary.steps
    assert stopped.summary.status is Status.STOPPED and f"t = {stopped.records[-1].t:.6g}" in stopped.summary.message
    assert [r.step for r in stopped.records] == list(range(first + 1)) and stopped.summary.steps == first
    assert np.array_equal(stopped.records[-1].P, every_step.records[first].P)


def test_keep_every_below_one_is_refused_naming_the_field():
    with pytest.raises(ConfigError, match=r"^solver\.keep_every: 0 < 1"):
        SolverOptions(keep_every=0).validate(0.1)
