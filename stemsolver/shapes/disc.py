"""A disc (a ball in 3D)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..compiled.jit import kernel
from ..errors import require_finite, require_positive
from .base import Obstacle, box_gap, primitive_kind, row
from .capsule import round_distance


@kernel(inline=True)
def distance(d, x, row, params, p):
    """Phi = |x - c| - radius and its gradient (the capsule of the point c)."""
    return round_distance(d, x, row, False)


@kernel(inline=True)
def bound(d, box, row, params, p):
    """The distance from the box to the centre, minus the radius: the least Phi over the box."""
    c0, c1, c2, _, _, _, radius = row
    return box_gap(d, box, c0, c1, c2, c0, c1, c2) - radius


DISC = primitive_kind(distance, bound)


@dataclass(frozen=True)
class Disc(Obstacle):
    """The open disc (ball in 3D) of the given centre and radius."""

    center: tuple[float, ...]
    radius: float
    name = "disc"
    aliases = ("ball",)

    @property
    def dim(self) -> int:
        return len(self.center)

    def validate(self, prefix):
        require_finite(f"{prefix}.center", self.center)
        require_positive(f"{prefix}.radius", self.radius)

    def primitives(self):
        return [(DISC, row(self.center, (), self.radius))]

    def bounds(self):
        c = np.asarray(self.center, dtype=float)
        return c - self.radius, c + self.radius

    def size(self):
        return float(self.radius)

    def winding_center(self):
        return np.asarray(self.center, dtype=float)

    def drawing(self, extent, color):
        half = [[self.radius] * self.dim]
        if self.dim == 2:
            return [("", "Ellipses2D", dict(centers=[self.center], half_sizes=half, colors=color))]
        return [("", "Ellipsoids3D", dict(centers=[self.center], half_sizes=half, colors=color, fill_mode="solid"))]
