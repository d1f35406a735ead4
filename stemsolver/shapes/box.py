"""An axis-aligned box (a square in 2D): corners, and a normal that jumps across them."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..compiled.jit import kernel
from ..errors import ConfigError, require_finite, require_positive
from .base import Obstacle, box_gap, primitive_kind, row


@kernel(inline=True)
def box_axis(q, rel, half, inside, face, out2, is_out):
    """One axis of the box's distance: the gap |rel| - half beyond the face, the deepest axis so far
    (inside, face), the sum of the squared gaps outside and whether the point is outside; returns
    these and the axis' component of the unnormalised gradient."""
    gap = abs(rel) - half
    if gap > inside:
        inside, face = gap, q
    return max(gap, 0.0) * (1.0 if rel >= 0 else -1.0), inside, face, out2 + max(gap, 0.0) ** 2, is_out or gap > 0


@kernel(inline=True)
def distance(d, x, row, params, p):
    """Phi and n of the axis-aligned box centre c +- h: outside, the distance to the nearest boundary
    point and its gradient; inside, minus the depth below the nearest face and that face's normal."""
    x0, x1, x2 = x
    c0, c1, c2, h0, h1, h2, _ = row
    r0, r1, r2 = x0 - c0, x1 - c1, x2 - c2
    v0, inside, face, out2, is_out = box_axis(0, r0, h0, -np.inf, 0, 0.0, False)
    v1, inside, face, out2, is_out = box_axis(1, r1, h1, inside, face, out2, is_out)
    v2 = 0.0
    if d == 3:
        v2, inside, face, out2, is_out = box_axis(2, r2, h2, inside, face, out2, is_out)
    outside = math.sqrt(out2)
    if is_out:  # the gradient of the distance to the nearest boundary point
        v0, v1, v2 = v0 / outside, v1 / outside, v2 / outside
    else:  # the face of least depth
        rel = r0 if face == 0 else (r1 if face == 1 else r2)
        sign = 1.0 if rel >= 0 else -1.0
        v0, v1, v2 = (sign if face == 0 else 0.0), (sign if face == 1 else 0.0), (sign if face == 2 else 0.0)
    return outside + min(inside, 0.0), v0, v1, v2


@kernel(inline=True)
def bound(d, box, row, params, p):
    """The gap between the box of points and this box c +- h (0 where they overlap)."""
    c0, c1, c2, h0, h1, h2, _ = row
    return box_gap(d, box, c0 - h0, c1 - h1, c2 - h2, c0 + h0, c1 + h1, c2 + h2)


BOX = primitive_kind(distance, bound)


@dataclass(frozen=True)
class Box(Obstacle):
    """The open axis-aligned box centre +- half_size (a square in 2D)."""

    center: tuple[float, ...]
    half_size: tuple[float, ...]
    name = "box"

    @property
    def dim(self) -> int:
        return len(self.center)

    def validate(self, prefix):
        require_finite(f"{prefix}.center", self.center)
        for i, h in enumerate(self.half_size):
            require_positive(f"{prefix}.half_size[{i}]", h)
        if len(self.half_size) != len(self.center):
            raise ConfigError(f"{prefix}.half_size", "has a different dimension from center", "give both with the same length")

    def primitives(self):
        return [(BOX, row(self.center, self.half_size))]

    def bounds(self):
        c, h = np.asarray(self.center, dtype=float), np.asarray(self.half_size, dtype=float)
        return c - h, c + h

    def size(self):
        """The smallest half side."""
        return float(min(self.half_size))

    def winding_center(self):
        return np.asarray(self.center, dtype=float)

    def drawing(self, extent, color):
        if self.dim == 2:
            return [("", "Boxes2D", dict(centers=[self.center], half_sizes=[self.half_size], colors=color))]
        return [("", "Boxes3D", dict(centers=[self.center], half_sizes=[self.half_size], colors=color,
                                     fill_mode="solid"))]
