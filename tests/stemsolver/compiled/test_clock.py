"""The clock the compiled kernels read (``stemsolver.compiled.clock.monotonic``): the clock of
``time.perf_counter``, so a kernel's own timing of its parts lies within the wall time Python sees."""
from __future__ import annotations

import time

import pytest

from stemsolver.compiled.clock import KERNEL_CLOCK, monotonic
from stemsolver.compiled.jit import kernel

pytestmark = pytest.mark.skipif(not KERNEL_CLOCK, reason="no clock_gettime in this C library")


@kernel
def reading():
    return monotonic()


@kernel
def timed_sum(n):
    """The seconds of a loop of n square roots, by the kernel's clock, and the loop's sum."""
    start = monotonic()
    total = 0.0
    for i in range(n):
        total += i ** 0.5
    return monotonic() - start, total


def test_a_kernel_reads_the_clock_of_perf_counter():
    reading()
    for _ in range(5):
        before = time.perf_counter()
        now = reading()
        after = time.perf_counter()
        assert before <= now <= after


def test_a_kernel_s_timing_of_its_loop_lies_within_the_wall_time_of_its_call():
    timed_sum(10)
    clock = time.perf_counter()
    inside, total = timed_sum(20_000_000)
    wall = time.perf_counter() - clock
    assert total > 0 and 0 < inside <= wall
    assert inside > 0.5 * wall, "the loop is most of the call"
