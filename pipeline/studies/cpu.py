"""One core and single-threaded BLAS for a timed study or benchmark process."""
from __future__ import annotations

import os
import sys

THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def pin_one_core() -> None:
    """Single-threaded BLAS (re-executing if it was not set) and one CPU for this process."""
    if any(os.environ.get(v) != "1" for v in THREAD_VARIABLES):
        os.execve(sys.executable, [sys.executable, *sys.orig_argv[1:]],
                  {**os.environ, **dict.fromkeys(THREAD_VARIABLES, "1")})
    os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
