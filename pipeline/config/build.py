"""Turn a composed config into the solver's plain dataclasses.

Shapes (:data:`stemsolver.shapes.SHAPES`, the configurable ones in
:data:`pipeline.config.schema.SHAPES`) and initial stems are looked up by registered name; every domain check
raises :class:`stemsolver.ConfigError` with the dotted field name of the config,
so a bad config stops with one line that says what to fix.  The config's keys
and reach are checked before (:mod:`pipeline.config.checks`); here, the values:
a parameter the model would ignore is refused (gamma or delta0 on a tree stem,
the twist weight c1 in a planar scene), every object is validated, and the
grid and the constants are checked against the scene
(:func:`stemsolver.problem.model.check_resolution`).
"""
from __future__ import annotations

import dataclasses

import numpy as np
from omegaconf import DictConfig, OmegaConf

from stemsolver.problem.model import check_resolution

from .schema import OBSTACLE_FIELDS, SHAPES, ModelConf

from stemsolver import Clinging, ConfigError, CurveStem, Model, Scene, SolverOptions, StraightStem


def _value(v):
    """A config value as numbers: a number, a point (a tuple of numbers) or a tuple of points."""
    return tuple(_value(x) for x in v) if hasattr(v, "__len__") else float(v)


def _is_point(value) -> bool:
    return isinstance(value, tuple) and all(isinstance(x, float) for x in value)


def build_obstacle(conf, where: str):
    """The shape ``conf.shape`` of the given fields: those of the shape's class, all of them and no other
    (a field of another shape is named first: the likelier mistake is the shape)."""
    if conf.shape not in SHAPES:
        raise ConfigError(f"{where}.shape", f"unknown shape {conf.shape!r}", f"choose one of {', '.join(SHAPES)}")
    cls = SHAPES[conf.shape]
    needed = cls.config_fields()
    for name in OBSTACLE_FIELDS:
        if name not in needed and conf[name] is not None:
            raise ConfigError(f"{where}.{name}", f"is not a field of a {conf.shape}", f"a {conf.shape} takes {', '.join(needed)}")
    for name in needed:
        if conf[name] is None:
            raise ConfigError(f"{where}.{name}", f"is missing for a {conf.shape}", f"give {', '.join(needed)}")
    values = {name: _value(conf[name]) for name in needed}
    points = [name for name in needed if _is_point(values[name])]
    for name in points:
        if len(values[name]) not in (2, 3) or len(values[name]) != len(values[points[0]]):
            raise ConfigError(f"{where}.{name}", f"has {len(values[name])} coordinates, {points[0]} has "
                              f"{len(values[points[0]])}", "give every point of a shape 2 (planar) or 3 (spatial) coordinates")
    return cls(**values)


def graph_curve(coefficients):
    """x = sum c_i y^i as a curve u -> (x(u), u), the parameter being the height."""
    poly = np.polynomial.Polynomial(coefficients)
    return lambda u: np.stack((poly(u), u), axis=1)


def build_stem(conf, where: str = "scene.stem"):
    if conf.shape == "straight":
        return StraightStem(float(conf.length), _value(conf.direction))
    if conf.shape == "graph":
        if len(conf.coefficients) == 0:
            raise ConfigError(f"{where}.coefficients", "is empty", "give c_0, c_1, ... of x = sum c_i y^i, e.g. [0, 2, -1]")
        if len(conf.y_range) != 2:
            raise ConfigError(f"{where}.y_range", f"has {len(conf.y_range)} values", "give [y_start, y_end]")
        y0, y1 = _value(conf.y_range)
        if not y1 > y0:
            raise ConfigError(f"{where}.y_range", f"[{y0:g}, {y1:g}] is empty", "give y_end > y_start")
        return CurveStem(graph_curve([float(c) for c in conf.coefficients]), y0, y1)
    raise ConfigError(f"{where}.shape", f"unknown initial stem {conf.shape!r}", "choose straight or graph")


def build_scene(conf) -> Scene:
    obstacles = tuple(build_obstacle(o, f"scene.obstacles[{i}]") for i, o in enumerate(conf.obstacles))
    return Scene(build_stem(conf.stem), obstacles)


CLINGING_FIELDS = tuple(f.name for f in dataclasses.fields(Clinging))


def build_model(conf, dim: int = 2) -> Model:
    """The Model of ``model``: ``clinging: true`` with gamma, delta0 is a vine; gamma, delta0 on a
    tree stem and c1 (the twist weight of (E33)) in a planar scene would be ignored, so they are refused."""
    values = OmegaConf.to_container(conf, resolve=True)
    defaults = ModelConf()
    ignored = [name for name in CLINGING_FIELDS if not values["clinging"] and values[name] != getattr(defaults, name)]
    if ignored:
        raise ConfigError(f"model.{ignored[0]}", "is ignored by a tree stem (model.clinging = false)",
                          "set model.clinging=true for a vine, or leave it out")
    if dim == 2 and values["c1"] != defaults.c1:
        raise ConfigError("model.c1", "is the twist weight of (E33), ignored in a planar scene",
                          "leave it out, or give a spatial (3D) scene")
    clinging = Clinging(**{name: values.pop(name) for name in CLINGING_FIELDS})
    return Model(**{**values, "clinging": clinging if values["clinging"] else None})


def build_options(conf) -> SolverOptions:
    return SolverOptions(**OmegaConf.to_container(conf, resolve=True))


def build(cfg: DictConfig) -> tuple[Scene, Model, SolverOptions]:
    """Scene, model and solver options of a checked config (:func:`pipeline.config.checks.check`); validated."""
    scene = build_scene(cfg.scene)
    scene.validate()
    model, options = build_model(cfg.model, scene.dim), build_options(cfg.solver)
    model.validate()
    options.validate(scene.stem.birth_time(model.alpha))
    if options.tolerance is None:  # a ladder (solver.tolerance) checks the resolutions of its levels
        check_resolution(scene, model, options)
    return scene, model, options
