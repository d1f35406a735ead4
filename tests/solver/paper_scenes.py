"""The scenes of the paper's Section 7 and cached runs of them, shared by the solver tests.

Simulation 1: a tree stem (beta = 0.5, kappa = 1) from the initial shape
x = 1 - (y - 1)^2, 0 <= y <= 1, and one disc of radius 0.5 centred at (cx, 1.5).
Simulation 2: a vine (beta = 2, kappa = 1, delta0 = 0.05) grown straight up
from the origin (initial length 0.1) among the discs (0.1, 1.5) r = 0.5 and
(0.6, 4) r = 1, with the clinging strength gamma.
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np

from stemsolver import Clinging, CurveStem, Disc, Model, Scene, SolverOptions, StraightStem, simulate

SIM1_T = 4.0  # the stem has passed the disc's top (y = 2) well before t = 4
SIM2_T = 9.0  # the final time of the Section 7 outcomes (see test_section7.py)
SIM2_DISCS = (Disc((0.1, 1.5), 0.5), Disc((0.6, 4.0), 1.0))


def parabola(u: np.ndarray) -> np.ndarray:
    """The initial shape of Simulation 1, x = 1 - (y - 1)^2 with y = u in [0, 1]."""
    return np.stack((1.0 - (u - 1.0) ** 2, u), axis=-1)


def simulation1(cx: float) -> tuple[Scene, Model]:
    return Scene(CurveStem(parabola, 0.0, 1.0), (Disc((cx, 1.5), 0.5),)), Model(beta=0.5, kappa=1.0)


def simulation2(gamma: float, alpha: float = np.inf) -> tuple[Scene, Model]:
    return (Scene(StraightStem(0.1, (0.0, 1.0)), SIM2_DISCS),
            Model(beta=2.0, kappa=1.0, clinging=Clinging(gamma, 0.05), alpha=alpha))


@lru_cache(maxsize=None)
def run_simulation1(cx: float, ds: float, T: float = SIM1_T, scheme: str = SolverOptions.scheme):
    scene, model = simulation1(cx)
    return simulate(scene, model, SolverOptions(ds=ds, T=T, scheme=scheme))


@lru_cache(maxsize=None)
def run_simulation2(gamma: float, ds: float, T: float = SIM2_T, scheme: str = SolverOptions.scheme):
    scene, model = simulation2(gamma)
    return simulate(scene, model, SolverOptions(ds=ds, T=T, scheme=scheme))
