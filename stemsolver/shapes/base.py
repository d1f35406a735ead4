"""The obstacle shape: one class that owns everything the solver and the pipeline ask of a shape.

An obstacle Omega is an open set with a signed distance Phi (sdist): Phi > 0
outside, Phi < 0 inside, and ``n = grad Phi``, the outer unit normal of the
nearest boundary point.  A shape is one module of this package holding one
subclass of :class:`Obstacle`, a frozen dataclass whose fields are its config
fields.  Defining the subclass registers it in :data:`SHAPES` under its
``name`` (and ``aliases``), where the config schema, the scene builder, the
recording and the outcomes find it; the module registers the primitive kinds
of its distance kernels with :func:`primitive_kind`, where the compiled dispatch
of :mod:`stemsolver.shapes.kernels` finds them.  The package imports every module
of its folder, so adding a shape is adding one module.

What a shape owns:

- config fields (the dataclass fields) and :meth:`Obstacle.validate`;
- :meth:`Obstacle.size`, the length scale its boundary bends on (the grid
  check of :func:`stemsolver.problem.model.check_resolution`);
- :meth:`Obstacle.winding_center` and :meth:`Obstacle.winding_axis`, the geometry of
  the outcomes (:mod:`stemsolver.run.outcomes`);
- :meth:`Obstacle.drawing`, its picture in the recording as plain data;
- :meth:`Obstacle.primitives`, its rows of the distance kernels.

A primitive kind is two inline kernels of the same arguments: ``distance(d, x,
row, params, p)`` gives ``(Phi, n0, n1, n2)`` at the point ``x = (x0, x1, x2)``
and ``bound(d, box, row, params, p)`` a lower bound of max(Phi, 0) over the box
``(lo0, lo1, lo2, hi0, hi1, hi2)``, ``row`` being the primitive's WIDTH
parameters, row p of ``params`` (a tuple: numbers, so the compiled loops hold
them in registers) and ``d`` the dimension (the third coordinates are read only
when d = 3).  A primitive with more parameters than a row (a polygon's edges)
reads them from the rows after p, whose own kind gives Phi = inf and bound inf.
An obstacle is the union of its primitives: Phi = min over them (exact
outside), its bound the least of theirs.
"""
from __future__ import annotations

import dataclasses
import math
from typing import ClassVar

import numpy as np

from ..compiled.jit import kernel

WIDTH = 7  # parameters of a primitive: two points of up to 3 coordinates and a radius

#: Every shape by its config name (aliases included), in the order the modules define them.
SHAPES: dict[str, type[Obstacle]] = {}
#: (distance, bound) of every primitive kind of the distance kernels; a kind's code is its index.
KINDS: list[tuple] = []


def primitive_kind(distance, bound) -> int:
    """Register a primitive kind (see the module docstring); returns its code, the entry of ``kinds``."""
    KINDS.append((distance, bound))
    return len(KINDS) - 1


def row(first, second=(), radius: float = 0.0) -> np.ndarray:
    """A primitive's row of parameters: first point at [0:d], second at [3:3+d], radius at [6]."""
    out = np.zeros(WIDTH)
    out[:len(first)] = first
    out[3:3 + len(second)] = second
    out[6] = radius
    return out


@kernel(inline=True)
def box_gap(d, box, s0, s1, s2, t0, t1, t2):
    """The distance between the box ``(lo, hi)`` and the axis-aligned box [s, t]: 0 where they meet."""
    l0, l1, l2, h0, h1, h2 = box
    gap2 = 0.0 + max(max(s0 - h0, l0 - t0), 0.0) ** 2 + max(max(s1 - h1, l1 - t1), 0.0) ** 2
    if d == 3:
        gap2 += max(max(s2 - h2, l2 - t2), 0.0) ** 2
    return math.sqrt(gap2)


class Obstacle:
    """Base class of the shapes: a bounded or unbounded open set with a signed distance.

    Subclasses set ``name`` (the config's ``shape``), optionally ``aliases``, and
    ``configurable = False`` for a shape the config cannot give (a union).
    """

    name: ClassVar[str] = "obstacle"
    aliases: ClassVar[tuple[str, ...]] = ()
    configurable: ClassVar[bool] = True

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        for name in (cls.name, *cls.aliases):
            SHAPES[name] = cls

    @classmethod
    def config_fields(cls) -> tuple[str, ...]:
        """The names of the shape's parameters, its fields in the config."""
        return tuple(f.name for f in dataclasses.fields(cls))

    @property
    def dim(self) -> int:
        raise NotImplementedError

    def validate(self, prefix: str) -> None:
        """Raise :class:`stemsolver.ConfigError` naming ``prefix.field`` for a bad parameter."""
        raise NotImplementedError

    def primitives(self) -> list[tuple[int, np.ndarray]]:
        """The shape as (kind, parameters) rows of the distance kernels (several for a union)."""
        raise NotImplementedError

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounding box (may be infinite)."""
        raise NotImplementedError

    def size(self) -> float:
        """The length scale the boundary bends on (a radius, a half side); inf if it is flat."""
        return np.inf

    def winding_center(self) -> np.ndarray | None:
        """The centre c_i that the winding and the pass side of the outcomes refer to, or None."""
        return None

    def winding_axis(self, axis) -> np.ndarray:
        """The axis of the winding about the shape in 3D: ``axis`` unless the shape has one of its own."""
        return np.asarray(axis, dtype=float)

    def drawing(self, extent: float, color) -> list[tuple[str, str, dict]]:
        """How the recording draws the shape in ``color`` (RGB): (entity subpath, Rerun archetype name,
        its fields as plain numbers and arrays) for each piece; ``extent`` is the half-length of a drawn
        unbounded boundary."""
        raise NotImplementedError

    def sdist(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(Phi, n) at the points x (M, d)."""
        from .kernels import ShapeArrays  # built from every shape of the package, after this module

        phi, normal, _ = ShapeArrays.of((self,)).sdist(x)
        return phi, normal
