"""A half-plane (a half-space in 3D): the ground, a wall."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..compiled.jit import kernel
from ..errors import ConfigError, require_finite
from .base import Obstacle, primitive_kind, row


@kernel(inline=True)
def distance(d, x, row, params, p):
    """Phi = (x - a) . n and its gradient n for the half-plane (half-space) through a with outer unit
    normal n."""
    x0, x1, x2 = x
    a0, a1, a2, n0, n1, n2, _ = row
    value = 0.0 + (x0 - a0) * n0 + (x1 - a1) * n1
    if d == 3:
        value += (x2 - a2) * n2
    return value, n0, n1, n2


@kernel(inline=True)
def bound(d, box, row, params, p):
    """Phi at the corner of the box deepest along -n: the least Phi over the box."""
    l0, l1, l2, h0, h1, h2 = box
    a0, a1, a2, n0, n1, n2, _ = row
    value = 0.0 + ((l0 if n0 >= 0 else h0) - a0) * n0 + ((l1 if n1 >= 0 else h1) - a1) * n1
    if d == 3:
        value += ((l2 if n2 >= 0 else h2) - a2) * n2
    return value


HALF_PLANE = primitive_kind(distance, bound)


def _unit(v: np.ndarray) -> np.ndarray:
    norm = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(norm > 0, norm, 1.0)


@dataclass(frozen=True)
class HalfPlane(Obstacle):
    """The open half-plane (half-space) behind a boundary point, facing ``normal``.

    Omega = {x : normal . (x - point) < 0}: the ground is
    ``HalfPlane(point=(0, -0.1), normal=(0, 1))``.
    """

    point: tuple[float, ...]
    normal: tuple[float, ...]
    name = "half_plane"
    aliases = ("half_space",)

    @property
    def dim(self) -> int:
        return len(self.point)

    def validate(self, prefix):
        require_finite(f"{prefix}.point", self.point)
        require_finite(f"{prefix}.normal", self.normal)
        if len(self.normal) != len(self.point):
            raise ConfigError(f"{prefix}.normal", "has a different dimension from point", "give both with the same length")
        if np.linalg.norm(self.normal) == 0:
            raise ConfigError(f"{prefix}.normal", "is the zero vector", "give a nonzero outer normal")

    def primitives(self):
        return [(HALF_PLANE, row(self.point, _unit(np.asarray(self.normal, dtype=float))))]

    def bounds(self):
        inf = np.full(self.dim, np.inf)
        return -inf, inf

    def drawing(self, extent, color):
        """A piece of the boundary line (a square of the boundary plane in 3D) of half-length ``extent``."""
        p = np.asarray(self.point, dtype=float)
        n = np.asarray(self.normal, dtype=float) / np.linalg.norm(self.normal)
        if self.dim == 2:
            tangent = np.array([-n[1], n[0]])
            return [("", "LineStrips2D", dict(strips=[[p - extent * tangent, p + extent * tangent]], colors=color))]
        e1 = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(n, e1)
        quad = p + extent * np.array([e1 + e2, e1 - e2, -e1 - e2, -e1 + e2])
        return [("", "Mesh3D", dict(vertex_positions=quad, triangle_indices=[[0, 1, 2], [0, 2, 3]],
                                    albedo_factor=color))]
