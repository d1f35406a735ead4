"""stemsolver: the numerical core of the stem and vine growth model of
Bressan, Palladino and Shen, "Growth Models for Tree Stems and Vines".

Three lines from a notebook::

    from stemsolver import *
    run = simulate(Scene(StraightStem(0.1, (0.0, 1.0)), (Disc((0.1, 1.5), 0.5),)),
                   Model(beta=2, kappa=1, clinging=Clinging(7, 0.05)), SolverOptions(ds=0.01, T=6))
"""
from .errors import ConfigError
from .problem.initial import CurveStem, StraightStem
from .problem.model import Clinging, Model, Scene, SolverOptions, active_effects
from .shapes.box import Box
from .shapes.capsule import Capsule
from .shapes.disc import Disc
from .shapes.half_plane import HalfPlane
from .shapes.union import Union
from .run.records import RunSummary, Status, StepBlock, StepRecord
from .run.solver import Run, Simulation, simulate
from .run.ladder import Ladder, run_ladder

__all__ = [
    "Box", "Capsule", "Clinging", "ConfigError", "CurveStem", "Disc", "HalfPlane", "Model", "Run",
    "RunSummary", "Scene", "Simulation", "SolverOptions", "Status", "StepBlock", "StepRecord", "StraightStem", "Union",
    "Ladder", "active_effects", "run_ladder", "simulate",
]
