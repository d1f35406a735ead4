"""Obstacles Omega: one module per shape, found by the registries of :mod:`stemsolver.shapes.base`.

Every module of this folder but the machinery (:data:`MACHINERY`) is a shape and
is imported here, in name order, before the compiled dispatch of
:mod:`stemsolver.shapes.kernels` is built from the kinds they registered; so a
new shape is one new module, and its class is ``SHAPES[name]``.
:mod:`stemsolver.shapes.field` queries the distances near the stem.
"""
from __future__ import annotations

import importlib
import pkgutil

from .base import KINDS, SHAPES, Obstacle

MACHINERY = ("base", "kernels", "field")

for _module in pkgutil.iter_modules(__path__):
    if _module.name not in MACHINERY:
        importlib.import_module(f"{__name__}.{_module.name}")

from .kernels import BLOCK, ShapeArrays, evaluate, lower_bounds, nearest, signed_distance  # noqa: E402

__all__ = ["BLOCK", "KINDS", "SHAPES", "Obstacle", "ShapeArrays", "evaluate", "lower_bounds", "nearest",
           "signed_distance"]
