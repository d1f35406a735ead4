"""Cached runs of the paper's Section 7 scenes (:mod:`stemsolver.problem.paper`), shared by the solver tests."""
from __future__ import annotations

from functools import lru_cache

from stemsolver import SolverOptions, simulate
from stemsolver.problem.paper import simulation1, simulation2

SIM1_T = 4.0  # the stem has passed the disc's top (y = 2) well before t = 4
SIM2_T = 9.0  # the final time of the Section 7 outcomes (see test_section7.py)
SIM2_DISCS = simulation2()[0].obstacles


@lru_cache(maxsize=None)
def run_simulation1(cx: float, ds: float, T: float = SIM1_T, scheme: str = SolverOptions.scheme):
    scene, model = simulation1(cx)
    return simulate(scene, model, SolverOptions(ds=ds, T=T, scheme=scheme))


@lru_cache(maxsize=None)
def run_simulation2(gamma: float, ds: float, T: float = SIM2_T, scheme: str = SolverOptions.scheme):
    scene, model = simulation2(gamma)
    return simulate(scene, model, SolverOptions(ds=ds, T=T, scheme=scheme))
