"""A capsule: all points within ``radius`` of a segment [a, b] (a branch; a disc is the capsule of a point)."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..compiled.jit import kernel
from ..errors import ConfigError, require_finite, require_positive
from .base import Obstacle, box_gap, primitive_kind, row


@kernel(inline=True)
def round_distance(d, x, row, segment):
    """Phi = |x - y| - radius and its gradient, y the point of the segment [a, b] nearest to x
    (``segment``; a disc (ball) is the capsule of the point a: y = a)."""
    x0, x1, x2 = x
    a0, a1, a2, b0, b1, b2, radius = row
    tau = 0.0
    if segment:
        num = 0.0 + (x0 - a0) * (b0 - a0) + (x1 - a1) * (b1 - a1)
        den = 0.0 + (b0 - a0) * (b0 - a0) + (b1 - a1) * (b1 - a1)
        if d == 3:
            num += (x2 - a2) * (b2 - a2)
            den += (b2 - a2) * (b2 - a2)
        tau = min(max(num / den, 0.0), 1.0)
    v0, v1 = x0 - (a0 + tau * (b0 - a0)), x1 - (a1 + tau * (b1 - a1))
    v2 = x2 - (a2 + tau * (b2 - a2)) if d == 3 else 0.0
    r2 = 0.0 + v0 ** 2 + v1 ** 2
    if d == 3:
        r2 += v2 ** 2
    r = math.sqrt(r2)
    norm = r if r > 0 else 1.0
    return r - radius, v0 / norm, v1 / norm, v2 / norm if d == 3 else 0.0  # no division for the plane's zero


@kernel(inline=True)
def distance(d, x, row, params, p):
    """Phi and n of the capsule around [a, b] (:func:`round_distance`)."""
    return round_distance(d, x, row, True)


@kernel(inline=True)
def bound(d, box, row, params, p):
    """The gap between the box and the capsule's bounding box."""
    a0, a1, a2, b0, b1, b2, radius = row
    return box_gap(d, box, min(a0, b0) - radius, min(a1, b1) - radius, min(a2, b2) - radius,
                   max(a0, b0) + radius, max(a1, b1) + radius, max(a2, b2) + radius)


CAPSULE = primitive_kind(distance, bound)


def outline(a: np.ndarray, b: np.ndarray, r: float, samples: int = 32) -> np.ndarray:
    """Closed outline of the planar capsule around [a, b]: two half circles joined by sides."""
    u = (b - a) / np.linalg.norm(b - a)
    angle = np.arctan2(u[1], u[0])
    cap = np.linspace(-np.pi / 2, np.pi / 2, samples)
    front = b + r * np.stack((np.cos(angle + cap), np.sin(angle + cap)), axis=1)
    back = a + r * np.stack((np.cos(angle + np.pi + cap), np.sin(angle + np.pi + cap)), axis=1)
    return np.vstack((front, back, front[:1]))


def quaternion_from_z(u: np.ndarray) -> list[float]:
    """The unit quaternion (x, y, z, w) turning e3 into the unit vector u (about the axis e3 x u)."""
    axis = np.array([-u[1], u[0], 0.0])
    sin = float(np.linalg.norm(axis))
    angle = np.arctan2(sin, u[2])  # accurate near both poles, unlike arccos
    direction = axis / sin if sin > 0 else np.array([1.0, 0.0, 0.0])
    return [*(np.sin(angle / 2) * direction).tolist(), float(np.cos(angle / 2))]


@dataclass(frozen=True)
class Capsule(Obstacle):
    """All points within ``radius`` of the segment [a, b]: a branch seen side-on
    in 2D, a finite cylinder with round caps along any axis in 3D."""

    a: tuple[float, ...]
    b: tuple[float, ...]
    radius: float
    name = "capsule"

    @property
    def dim(self) -> int:
        return len(self.a)

    def validate(self, prefix):
        require_finite(f"{prefix}.a", self.a)
        require_finite(f"{prefix}.b", self.b)
        require_positive(f"{prefix}.radius", self.radius)
        if np.allclose(self.a, self.b):
            raise ConfigError(f"{prefix}.b", "equals a", "give a segment of positive length (or use a disc)")

    def primitives(self):
        return [(CAPSULE, row(self.a, self.b, self.radius))]

    def bounds(self):
        a, b = np.asarray(self.a, dtype=float), np.asarray(self.b, dtype=float)
        return np.minimum(a, b) - self.radius, np.maximum(a, b) + self.radius

    def size(self):
        return float(self.radius)

    def winding_center(self):
        """The midpoint of the axis."""
        return 0.5 * (np.asarray(self.a, dtype=float) + np.asarray(self.b, dtype=float))

    def winding_axis(self, axis):
        """The capsule's own axis b - a: a vine twines around a branch."""
        return np.asarray(self.b, dtype=float) - np.asarray(self.a, dtype=float)

    def drawing(self, extent, color):
        a, b = np.asarray(self.a, dtype=float), np.asarray(self.b, dtype=float)
        if self.dim == 2:
            return [("", "LineStrips2D", dict(strips=[outline(a, b, self.radius)], colors=color))]
        length = float(np.linalg.norm(b - a))
        return [("", "Capsules3D", dict(lengths=[length], radii=[self.radius], translations=[a],
                                        quaternions=[quaternion_from_z((b - a) / length)], colors=color,
                                        fill_mode="solid"))]
