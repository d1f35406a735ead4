"""Turn a composed config into the solver's plain dataclasses.

Shapes and initial stems are looked up by registered name; every domain check
raises :class:`stemsolver.ConfigError` with the dotted field name, so a bad
config stops with one line that says what to fix.
"""
from __future__ import annotations

import numpy as np
from omegaconf import DictConfig

from stemsolver import (Box, Capsule, Clinging, ConfigError, CurveStem, Disc, HalfPlane, Model, Scene,
                        SolverOptions, StraightStem)

SHAPES = {
    "disc": (Disc, ("center", "radius")),
    "ball": (Disc, ("center", "radius")),
    "half_plane": (HalfPlane, ("point", "normal")),
    "half_space": (HalfPlane, ("point", "normal")),
    "capsule": (Capsule, ("a", "b", "radius")),
    "box": (Box, ("center", "half_size")),
}
OBSTACLE_FIELDS = ("center", "radius", "point", "normal", "a", "b", "half_size")


def _value(v):
    return tuple(float(x) for x in v) if hasattr(v, "__len__") else float(v)


def build_obstacle(conf, where: str):
    if conf.shape not in SHAPES:
        raise ConfigError(f"{where}.shape", f"unknown shape {conf.shape!r}", f"choose one of {', '.join(SHAPES)}")
    cls, needed = SHAPES[conf.shape]
    for name in OBSTACLE_FIELDS:
        given = conf[name] is not None
        if name in needed and not given:
            raise ConfigError(f"{where}.{name}", f"is missing for a {conf.shape}", f"give {', '.join(needed)}")
        if name not in needed and given:
            raise ConfigError(f"{where}.{name}", f"is not a field of a {conf.shape}", f"a {conf.shape} takes {', '.join(needed)}")
    return cls(**{name: _value(conf[name]) for name in needed})


def graph_curve(coefficients):
    """x = sum c_i y^i as a curve u -> (x(u), u), the parameter being the height."""
    poly = np.polynomial.Polynomial(coefficients)
    return lambda u: np.stack((poly(u), u), axis=1)


def build_stem(conf, where: str = "scene.stem"):
    if conf.shape == "straight":
        return StraightStem(float(conf.length), _value(conf.direction))
    if conf.shape == "graph":
        y0, y1 = _value(conf.y_range)
        return CurveStem(graph_curve([float(c) for c in conf.coefficients]), y0, y1)
    raise ConfigError(f"{where}.shape", f"unknown initial stem {conf.shape!r}", "choose straight or graph")


def build_scene(conf) -> Scene:
    obstacles = tuple(build_obstacle(o, f"scene.obstacles[{i}]") for i, o in enumerate(conf.obstacles))
    return Scene(build_stem(conf.stem), obstacles)


def build_model(conf) -> Model:
    clinging = Clinging(float(conf.gamma), float(conf.delta0)) if conf.clinging else None
    return Model(beta=float(conf.beta), kappa=float(conf.kappa), clinging=clinging, alpha=float(conf.alpha),
                 c1=float(conf.c1), c2=float(conf.c2))


def build_options(conf) -> SolverOptions:
    return SolverOptions(ds=float(conf.ds), T=float(conf.T), dt=None if conf.dt is None else float(conf.dt),
                         scheme=str(conf.scheme), pushout_tol=float(conf.pushout_tol),
                         pushout_max_iter=int(conf.pushout_max_iter), contact_margin=float(conf.contact_margin),
                         breakdown_rate=float(conf.breakdown_rate))


def build(cfg: DictConfig) -> tuple[Scene, Model, SolverOptions]:
    """Scene, model and solver options of a composed config; validated."""
    scene, model, options = build_scene(cfg.scene), build_model(cfg.model), build_options(cfg.solver)
    scene.validate()
    model.validate()
    options.validate(scene.stem.arc_length())
    return scene, model, options
