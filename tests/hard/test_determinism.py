"""The same config run twice gives bit-identical per-step scalars (timing columns apart)."""
from __future__ import annotations

import numpy as np
import pytest

from tests.hard.conftest import run_hard


def table(run) -> list[dict]:
    return [{k: v for k, v in rec.scalars().items() if not k.startswith("seconds_")} for rec in run.records]


@pytest.mark.parametrize("name, overrides", [
    ("two_contacts", ()),                     # two obstacles in contact at once
    ("near_breakdown_1e-2", ()),              # trust-region rounds with bisection
    ("stiff_weights", ("solver.ds=0.05",)),   # clinging vine, stiff weights
    ("near_breakdown_1e-4", ()),              # a breakdown
])
def test_same_config_same_numbers(name, overrides):
    first, second = run_hard(name, *overrides), run_hard(name, *overrides)
    assert table(first) == table(second)
    assert all(np.array_equal(a.P, b.P) and np.array_equal(a.mu, b.mu) and np.array_equal(a.chi, b.chi)
               for a, b in zip(first.records, second.records))
    assert (first.summary.status, first.summary.message, first.summary.counters) == \
        (second.summary.status, second.summary.message, second.summary.counters)
