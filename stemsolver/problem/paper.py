"""The scenes and models of the paper's simulations (Section 7), defined once.

Simulation 1: a tree stem (beta = 0.5, kappa = 1) from the initial shape
x = 1 - (y - 1)^2, 0 <= y <= 1, and one disc of radius 0.5 centred at
(cx, 1.5): cx = 1.2 in the left plot (the stem bends to the left of the disc),
cx = 1.25 in the right plot (to the right).
Simulation 2: a vine (beta = 2, kappa = 1, delta0 = 0.05) grown straight up
from the origin (initial length 0.1) among the discs (0.1, 1.5) r = 0.5 and
(0.6, 4) r = 1, with the clinging strength gamma (3, 4 and 7 in the paper).

The app's experiments ``simulation1_left``, ``simulation1_right`` and
``two_obstacles`` (``conf/``) are the same scenes; the tests check that they
agree.  ``dim = 3`` gives Simulation 2 in the vertical plane (x, z) of space,
where the solver runs it as a 3D problem with the same curve.
"""
from __future__ import annotations

import math

import numpy as np

from .initial import CurveStem, StraightStem
from .model import Clinging, Model, Scene
from ..shapes.disc import Disc

SIM1_LEFT, SIM1_RIGHT = 1.2, 1.25  # the disc's centre x of the left and right plots
SIM1_RADIUS, SIM1_HEIGHT = 0.5, 1.5
SIM2_DISCS = ((0.1, 1.5, 0.5), (0.6, 4.0, 1.0))  # centre x, centre y, radius
SIM2_STEM = 0.1  # the initial length
SIM2_GAMMA = 7.0  # the clinging strength of the default experiment: the vine curls around the small disc


def parabola(u: np.ndarray) -> np.ndarray:
    """The initial shape of Simulation 1, x = 1 - (y - 1)^2 with y = u in [0, 1]."""
    return np.stack((1.0 - (u - 1.0) ** 2, u), axis=-1)


def simulation1(cx: float = SIM1_LEFT) -> tuple[Scene, Model]:
    """Simulation 1 with the disc centred at (cx, 1.5)."""
    return (Scene(CurveStem(parabola, 0.0, 1.0), (Disc((cx, SIM1_HEIGHT), SIM1_RADIUS),)),
            Model(beta=0.5, kappa=1.0))


def simulation2(gamma: float = SIM2_GAMMA, alpha: float = math.inf, dim: int = 2) -> tuple[Scene, Model]:
    """Simulation 2 with clinging strength gamma (and elongation rate alpha), in the plane or in space."""
    def point(x: float, y: float) -> tuple[float, ...]:
        return (x, y) if dim == 2 else (x, 0.0, y)

    discs = tuple(Disc(point(x, y), r) for x, y, r in SIM2_DISCS)
    return (Scene(StraightStem(SIM2_STEM, point(0.0, 1.0)), discs),
            Model(beta=2.0, kappa=1.0, clinging=Clinging(gamma, 0.05), alpha=alpha))
