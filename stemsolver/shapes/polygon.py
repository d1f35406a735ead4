"""A polygon: the inside of a closed simple polygon in the plane, convex or not (a wall with a step).

Its rows in the distance kernels are a head and one row per edge after it,
counter-clockwise.  The head's formula reads the edge rows (the edge rows give
no Phi of their own) and its row holds the bounding box, the bound of the
broad phase.  Phi (sdist) is the signed distance of the edge of least
distance.  An edge [a, b) holds its start vertex a and not b (that is the next
edge's), so each point of the boundary belongs to one edge.  The sign is the
side of the edge's line where the nearest point is inside the edge, and the
side of the vertex's pseudo-normal (the sum of the outer normals of the two
edges that meet there) where it is the vertex: at a convex corner the points
nearest to it are outside, at a concave corner inside.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..compiled.jit import kernel
from ..errors import ConfigError, require_finite
from .base import Obstacle, primitive_kind, row
from .box import bound as box_bound


@kernel(inline=True)
def edge(x0, x1, a0, a1, m0, m1, b0, b1):
    """Phi and n = grad Phi of the edge [a, b) of outer unit normal (e1, -e0) / |e| (e = b - a, the
    polygon counter-clockwise), m the pseudo-normal at a: where the nearest point of the edge is
    inside it, the signed distance to its line and that normal; where it is a, +-|x - a| on the side
    of m and (x - a) / Phi (the edge's normal at a itself); where it is b, no Phi (inf: b is the
    next edge's)."""
    e0, e1 = b0 - a0, b1 - a1
    along, length2 = (x0 - a0) * e0 + (x1 - a1) * e1, e0 * e0 + e1 * e1
    if along >= length2:
        return np.inf, 0.0, 0.0
    length = math.sqrt(length2)
    if along > 0:
        return ((x0 - a0) * e1 - (x1 - a1) * e0) / length, e1 / length, -e0 / length
    v0, v1 = x0 - a0, x1 - a1
    r = math.sqrt(v0 * v0 + v1 * v1)
    if r == 0:
        return 0.0, e1 / length, -e0 / length
    sign = 1.0 if v0 * m0 + v1 * m1 >= 0 else -1.0
    return sign * r, sign * v0 / r, sign * v1 / r


@kernel(inline=True)
def distance(d, x, row, params, p):
    """Phi and n of the polygon whose row[6] edges are the rows after p: those of the edge of least |Phi|."""
    x0, x1, _ = x
    best, n0, n1 = np.inf, 0.0, 0.0
    for q in range(p + 1, p + 1 + int(row[6])):
        value, v0, v1 = edge(x0, x1, params[q, 0], params[q, 1], params[q, 2], params[q, 5], params[q, 3], params[q, 4])
        if abs(value) < abs(best):
            best, n0, n1 = value, v0, v1
    return best, n0, n1, 0.0


@kernel(inline=True)
def no_distance(d, x, row, params, p):
    """An edge row gives no Phi of its own: the head's formula reads it."""
    return np.inf, 0.0, 0.0, 0.0


@kernel(inline=True)
def no_bound(d, box, row, params, p):
    """An edge row gives no bound of its own: the head's bounding box bounds the polygon."""
    return np.inf


POLYGON = primitive_kind(distance, box_bound)  # the head's row is a box's, centre and half sides, and the edges
EDGE = primitive_kind(no_distance, no_bound)


def _cross(o, a, b) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def _on(p, q, r) -> bool:
    """Whether r, on the line through p and q, lies on the closed segment [p, q]."""
    return min(p[0], q[0]) <= r[0] <= max(p[0], q[0]) and min(p[1], q[1]) <= r[1] <= max(p[1], q[1])


def segments_meet(p, q, r, s) -> bool:
    """Whether the closed segments [p, q] and [r, s] have a point in common."""
    d1, d2, d3, d4 = _cross(r, s, p), _cross(r, s, q), _cross(p, q, r), _cross(p, q, s)
    if d1 * d2 < 0 and d3 * d4 < 0:
        return True
    return ((d1 == 0 and _on(r, s, p)) or (d2 == 0 and _on(r, s, q)) or
            (d3 == 0 and _on(p, q, r)) or (d4 == 0 and _on(p, q, s)))


@dataclass(frozen=True)
class Polygon(Obstacle):
    """The open inside of the closed simple polygon through ``vertices`` (x, y) in order, either way
    round: concave corners are allowed, edges that cross or touch are not."""

    vertices: tuple[tuple[float, ...], ...]
    name = "polygon"

    @property
    def dim(self) -> int:
        return len(self.vertices[0])

    def validate(self, prefix):
        n = len(self.vertices)
        if n < 3:
            raise ConfigError(f"{prefix}.vertices", f"has {n} vertices", "give at least 3 corners of a closed polygon")
        for i, vertex in enumerate(self.vertices):
            if len(vertex) != 2:
                raise ConfigError(f"{prefix}.vertices[{i}]", f"has {len(vertex)} coordinates",
                                  "give each corner as [x, y]: a polygon is planar")
            require_finite(f"{prefix}.vertices[{i}]", vertex)
        v = np.asarray(self.vertices, dtype=float)
        for i in range(n):
            if np.array_equal(v[i], v[(i + 1) % n]):
                raise ConfigError(f"{prefix}.vertices[{(i + 1) % n}]", f"repeats vertices[{i}]", "give each corner once")
        for i in range(n):
            for j in range(i + 1, n):
                p, q, r, s = v[i], v[(i + 1) % n], v[j], v[(j + 1) % n]
                if j == i + 1 or (i == 0 and j == n - 1):  # neighbours meet at their common corner only
                    shared, u, w = (q, p, s) if j == i + 1 else (p, q, r)
                    meet = _cross(shared, u, w) == 0 and np.dot(u - shared, w - shared) > 0
                else:
                    meet = segments_meet(p, q, r, s)
                if meet:
                    raise ConfigError(f"{prefix}.vertices", f"is not a simple polygon: edges {i} and {j} meet",
                                      "give the corners in order around the polygon, with no edges crossing")

    def counter_clockwise(self) -> np.ndarray:
        """The vertices (n, 2), counter-clockwise (positive signed area)."""
        v = np.asarray(self.vertices, dtype=float)
        following = np.roll(v, -1, axis=0)
        area = np.sum(v[:, 0] * following[:, 1] - following[:, 0] * v[:, 1])
        return v if area > 0 else v[::-1]

    def primitives(self):
        v = self.counter_clockwise()
        e = np.roll(v, -1, axis=0) - v
        outer = np.stack((e[:, 1], -e[:, 0]), axis=1) / np.linalg.norm(e, axis=1, keepdims=True)
        pseudo = outer + np.roll(outer, 1, axis=0)  # at vertex i: the edges i - 1 and i
        lo, hi = self.bounds()
        edges = [(EDGE, row((*v[i], pseudo[i, 0]), (*v[(i + 1) % len(v)], pseudo[i, 1]))) for i in range(len(v))]
        return [(POLYGON, row((lo + hi) / 2, (hi - lo) / 2, len(v))), *edges]

    def bounds(self):
        v = np.asarray(self.vertices, dtype=float)
        return v.min(axis=0), v.max(axis=0)

    def size(self):
        """Half the shortest edge."""
        v = np.asarray(self.vertices, dtype=float)
        return float(np.linalg.norm(np.roll(v, -1, axis=0) - v, axis=1).min() / 2)

    def winding_center(self):
        """The centroid of the polygon's area."""
        v = self.counter_clockwise()
        following = np.roll(v, -1, axis=0)
        cross = v[:, 0] * following[:, 1] - following[:, 0] * v[:, 1]
        return ((v + following) * cross[:, None]).sum(axis=0) / (3 * cross.sum())

    def drawing(self, extent, color):
        v = np.asarray(self.vertices, dtype=float)
        return [("", "LineStrips2D", dict(strips=[np.vstack((v, v[:1]))], colors=color))]
