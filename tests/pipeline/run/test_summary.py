"""The summary row (``pipeline.run.summary``) against what docs/outputs.md promises.

Each value is checked against an independent computation from its inputs: the
extremes (kept in memory by the run's sink ``pipeline.run.sinks.Extremes``) against
numpy's max and sum of the named metrics column, the final state
against the last record and :func:`stemsolver.run.outcomes.outcome_measures`, the
dotted columns against the nesting they flatten.
"""
from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

from pipeline.tables.metrics import METRICS
from pipeline.run.sinks import Extremes
from pipeline.run.summary import final_state, flatten, summary_row
from stemsolver import Disc, RunSummary, StepBlock, StepRecord
from stemsolver.run.outcomes import outcome_measures

OBSTACLES = (Disc((0.5, 1.0), 0.3), Disc((-1.0, 2.0), 0.5))


def record(step: int, P, t: float) -> StepRecord:
    P = np.asarray(P, dtype=float)
    empty = np.zeros(0)
    return StepRecord(step, t, P, np.zeros(0, dtype=int), empty, empty, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0, 0.0,
                      float(np.linalg.norm(np.diff(P, axis=0), axis=1).sum()))


def metrics_table(rows: int, seed: int = 0) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    return pd.DataFrame({m.name: rng.uniform(-1.0, 3.0, rows) for m in METRICS})


def extremes(metrics: pd.DataFrame) -> dict:
    """The summary's reductions of the rows of ``metrics``, streamed into the run's sink in blocks of 1, 2, 3, ...
    steps."""
    sink, first = Extremes(), 0
    while first < len(metrics):
        last = min(len(metrics), 2 * first + 1)
        steps = StepBlock.of([record(step, [[0.0, 0.0], [0.0, 0.1]], 0.1 * step) for step in range(first, last)])
        sink.on_block(steps, {name: column.to_numpy() for name, column in metrics.iloc[first:last].items()})
        first = last
    return sink.reductions()


def test_flatten_gives_dotted_keys_drops_none_and_keeps_number_lists_as_json():
    config = {
        "model": {"gamma": 7.0, "alpha": None, "clinging": {"delta0": 0.05}},
        "scene": {"obstacles": [{"radius": 0.5, "center": [0.1, 1.5]}, {"radius": 1, "name": None}],
                  "stem": {"direction": [0, 1]}},
        "solver": {"ds": 0.02, "paths": [[0, 1], [2, 3]], "mixed": [4, {"x": 5}], "empty": {}},
        "steps": 3,
    }
    assert flatten(config) == {
        "model.gamma": 7.0, "model.clinging.delta0": 0.05,
        "scene.obstacles.0.radius": 0.5, "scene.obstacles.0.center": "[0.1, 1.5]",
        "scene.obstacles.1.radius": 1, "scene.stem.direction": "[0, 1]",
        "solver.ds": 0.02, "solver.paths.0": "[0, 1]", "solver.paths.1": "[2, 3]",
        "solver.mixed.0": 4, "solver.mixed.1.x": 5,
        "steps": 3,
    }
    assert flatten(None) == {} and flatten(2.5) == {"": 2.5} and flatten([1.0, 2.0], "p") == {"p": "[1.0, 2.0]"}
    assert flatten({"a": 1}, "head") == {"head.a": 1}


def test_flatten_values_are_scalars_and_the_keys_rebuild_the_nesting():
    config = {"a": {"b": {"c": 1, "d": [1.5, 2.5]}, "e": [{"f": "x"}, {"g": {"h": True}}]}, "i": "text"}
    row = flatten(config)
    assert all(isinstance(v, (int, float, str, bool)) for v in row.values())
    rebuilt: dict = {}
    for key, value in row.items():
        *path, last = key.split(".")
        node = rebuilt
        for part in path:
            node = node.setdefault(part, {})
        node[last] = json.loads(value) if isinstance(value, str) and value.startswith("[") else value
    assert rebuilt == {"a": {"b": {"c": 1, "d": [1.5, 2.5]}, "e": {"0": {"f": "x"}, "1": {"g": {"h": True}}}},
                       "i": "text"}


def test_extremes_are_the_max_and_the_sum_over_the_steps_of_their_metric():
    metrics = metrics_table(17)
    out = extremes(metrics)
    expected = {}
    for m in METRICS:
        for how in m.reductions:
            column = {"max": f"max_{m.name}", "sum": f"total_{m.name}"}[how]
            expected[column] = {"max": np.max, "sum": np.sum}[how](metrics[m.name].to_numpy())
    assert out.keys() == expected.keys() and len(out) >= 8
    for column, value in expected.items():
        assert out[column] == pytest.approx(value, rel=1e-14), column
    assert out["total_mu_mass"] != out["max_mu_mass"]


def test_extremes_of_a_run_without_steps_are_nan():
    out = extremes(metrics_table(0))
    assert out and all(math.isnan(v) for v in out.values())


@pytest.mark.parametrize("dim", [2, 3])
def test_final_state_is_the_last_stem_with_its_outcome_measures(dim):
    s = np.linspace(0.0, 2.0, 41)
    curve = np.column_stack((0.3 * np.sin(2 * s), s)) if dim == 2 else np.column_stack((0.3 * np.sin(2 * s), 0.1 * s, s))
    obstacles = OBSTACLES if dim == 2 else (Disc((0.5, 0.0, 1.0), 0.3),)
    initial, final = record(0, curve[:5], 0.2), record(12, curve, 2.0)
    row = final_state(initial, final, obstacles)
    assert row["t_end"] == 2.0 and row["final_length"] == final.length
    tip = {f"final_tip_{c}": curve[-1, i] for i, c in enumerate("xyz"[:dim])}
    assert {k: v for k, v in row.items() if k.startswith("final_tip_")} == tip
    measures = outcome_measures(curve, obstacles, initial=curve[:5])
    assert "tip_turn" in measures
    assert {k: v for k, v in row.items() if k in measures} == measures and len(row) == 2 + dim + len(measures)


def run_summary(**changes) -> RunSummary:
    fields = dict(status="completed", message="", steps=12, t_end=2.0, effects=("contact", "gravity"),
                  seconds={"regular": 0.5, "pushout": 1.5}, counters={"qp_solves": np.int64(7), "psi_evaluations": 0})
    return RunSummary(**{**fields, **changes})


def test_the_summary_row_in_its_column_order_with_plain_finite_values_or_null():
    metrics = metrics_table(13)
    metrics.loc[3, "E_after"] = np.inf  # an overflowing step: the extreme is infinite, so null
    s = np.linspace(0.0, 2.0, 41)
    initial, final = record(0, np.column_stack((0 * s[:5], s[:5])), 0.2), record(12, np.column_stack((0 * s, s)), 2.0)
    head = {"experiment": "x", "overrides": "model.gamma=4"}
    parameters = {"model.gamma": np.float64(4.0), "model.alpha": math.inf, "solver.ds": 0.05}
    row = summary_row(head, extremes(metrics), run_summary(), initial, final, OBSTACLES, {"total": 3.0, "pushout": 2.0},
                      parameters)
    ext, fin = extremes(metrics), final_state(initial, final, OBSTACLES)
    order = [*head, "status", "message", "steps", *ext, *fin, "effects", "qp_solves", "psi_evaluations",
             "seconds_regular", "seconds_pushout", "seconds_total", *parameters]
    assert list(row) == order
    assert row["status"] == "completed" and row["steps"] == 12 and row["effects"] == "contact,gravity"
    assert row["seconds_pushout"] == 2.0, "the caller's wall time of a phase replaces the solver's"
    assert row["seconds_regular"] == 0.5 and row["seconds_total"] == 3.0
    assert row["max_E_after"] is None and row["model.alpha"] is None
    assert row["max_E_before"] == pytest.approx(metrics["E_before"].max())
    for key, value in row.items():
        assert value is None or type(value) in (int, float, str, bool), (key, type(value))
        assert not (isinstance(value, float) and not math.isfinite(value)), key
    assert type(row["qp_solves"]) is int and row["qp_solves"] == 7 and row["model.gamma"] == 4.0
    json.dumps(row, allow_nan=False)


def test_a_breakdown_is_flattened_into_the_row_and_a_run_without_a_stem_has_no_final_state():
    breakdown = {"t": 1.25, "s": 0.5, "node": 25, "point": [0.1, 1.2], "message": "no small push-out"}
    row = summary_row({}, extremes(metrics_table(0)), run_summary(status="breakdown", message="t = 1.25: no small push-out",
                                                            breakdown=breakdown), None, None, (),
                      {}, {})
    assert {k: v for k, v in row.items() if k.startswith("breakdown.")} == {
        "breakdown.t": 1.25, "breakdown.s": 0.5, "breakdown.node": 25, "breakdown.point": "[0.1, 1.2]",
        "breakdown.message": "no small push-out"}
    assert not any(k.startswith(("final_", "t_end", "winding_", "tip_")) for k in row)
    assert row["status"] == "breakdown" and all(row[c] is None for c in extremes(metrics_table(0)))
    assert row["message"] == "t = 1.25: no small push-out" and row["steps"] == 12
