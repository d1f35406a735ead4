"""Obstacles Omega with their signed distance Phi (sdist) and outer unit normal.

Every shape works in the plane and in space (the dimension is the length of its
points): a disc (a ball in 3D), a half-plane (half-space: ground, wall), a
capsule (a branch: all points within ``radius`` of a segment), an axis-aligned
box (a square: corners, a discontinuous normal) and a union of shapes.

``sdist(x)`` returns ``(Phi, n)`` for an array of points ``x`` of shape (M, d):
Phi > 0 outside, Phi < 0 inside, and ``n = grad Phi``, the outer normal of the
nearest boundary point.  The distances are compiled kernels over arrays of shape
parameters (:class:`ShapeArrays`: a union is the list of its primitives):
``evaluate`` is Phi and n of every obstacle at the points asked for, ``lower_bounds``
bounds Phi from below over boxes of points, which is what the broad phase of
:mod:`stemsolver.contact` needs to skip far obstacles without evaluating a
distance.  The dataclasses hold the parameters and their validation.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .errors import ConfigError, require_finite, require_positive
from .compiled.jit import kernel


DISC, HALF_PLANE, CAPSULE, BOX = range(4)  # primitive kinds of the distance kernels
WIDTH = 7  # parameters of a primitive: two points of up to 3 coordinates and a radius
BLOCK = 32  # consecutive points per block of the broad phase (module contact), passed to every ``evaluate``


def _unit(v: np.ndarray) -> np.ndarray:
    norm = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(norm > 0, norm, 1.0)


def _params(first, second=(), radius: float = 0.0) -> np.ndarray:
    """A primitive's row of parameters: first point at [0:d], second at [3:3+d], radius at [6]."""
    row = np.zeros(WIDTH)
    row[:len(first)] = first
    row[3:3 + len(second)] = second
    row[6] = radius
    return row


@kernel
def lower_bounds(lo, hi, offsets, kinds, params):
    """bound[b, o]: a lower bound of Phi_o over the box [lo_b, hi_b] (rows b of lo and hi), the
    least over the obstacle's primitives (the broad phase).  The primitives' bounds are written
    out in the loop over boxes, so the compiled code has no call per box."""
    (nb, d), n_obs = lo.shape, len(offsets) - 1
    bound = np.full((nb, n_obs), np.inf)
    for b in range(nb):
        for o in range(n_obs):
            for p in range(offsets[o], offsets[o + 1]):
                kind = kinds[p]
                if kind == HALF_PLANE:
                    value = 0.0
                    for q in range(d):
                        corner = lo[b, q] if params[p, 3 + q] >= 0 else hi[b, q]  # the corner deepest along -n
                        value += (corner - params[p, q]) * params[p, 3 + q]
                else:
                    gap2 = 0.0
                    for q in range(d):
                        first, second = params[p, q], params[p, 3 + q]
                        if kind == CAPSULE:
                            blo, bhi = min(first, second) - params[p, 6], max(first, second) + params[p, 6]
                        elif kind == BOX:
                            blo, bhi = first - second, first + second
                        else:
                            blo = bhi = first
                        gap2 += max(max(blo - hi[b, q], lo[b, q] - bhi), 0.0) ** 2
                    value = math.sqrt(gap2) - (params[p, 6] if kind == DISC else 0.0)
                bound[b, o] = min(bound[b, o], value)
    return bound


@kernel(inline=True)
def half_plane(d, x0, x1, x2, a0, a1, a2, n0, n1, n2):
    """Phi = (x - a) . n and its gradient n for the half-plane (half-space) through a with outer unit
    normal n (scalars in and out: the third coordinates are read only when d = 3)."""
    value = 0.0 + (x0 - a0) * n0 + (x1 - a1) * n1
    if d == 3:
        value += (x2 - a2) * n2
    return value, n0, n1, n2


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
def box(d, x0, x1, x2, c0, c1, c2, h0, h1, h2):
    """Phi and n of the axis-aligned box centre c +- h: outside, the distance to the nearest boundary
    point and its gradient; inside, minus the depth below the nearest face and that face's normal."""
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
def capsule(d, x0, x1, x2, a0, a1, a2, b0, b1, b2, radius, segment):
    """Phi = |x - y| - radius and its gradient, y the point of the segment [a, b] nearest to x
    (``segment``; a disc (ball) is the capsule of the point a: y = a)."""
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
    return r - radius, v0 / norm, v1 / norm, v2 / norm


@kernel
def evaluate(x, wanted, block, offsets, kinds, params, evaluations, merged):
    """Phi_o and n_o (sdist) of every obstacle o at every point x_j with wanted[j // block, o]
    (inf and 0 elsewhere), counted in evaluations[o]: (m, n_obs) and (m, n_obs, d), or with
    ``merged`` those of the nearest obstacle, (m, 1) and (m, 1, d), what :func:`nearest` makes of
    the first.  Obstacle o is the union of its primitives, Phi = min (exact outside), ties to the
    first primitive and, merged, to the first obstacle.  The shapes' formulas take and return
    numbers (:func:`half_plane`, :func:`box`, :func:`capsule`), so the compiled loop has no call
    per point and holds a point's coordinates in registers."""
    m, d = x.shape
    n_obs = len(offsets) - 1
    phi = np.full((m, 1 if merged else n_obs), np.inf)
    normal = np.zeros((m, 1 if merged else n_obs, d))
    for o in range(n_obs):
        col = 0 if merged else o
        count = 0
        for b in range(wanted.shape[0]):
            if not wanted[b, o]:
                continue
            for j in range(b * block, min((b + 1) * block, m)):
                count += 1
                x0, x1, x2 = x[j, 0], x[j, 1], x[j, 2] if d == 3 else 0.0
                for p in range(offsets[o], offsets[o + 1]):
                    kind = kinds[p]
                    a0, a1, a2, b0, b1, b2 = params[p, 0], params[p, 1], params[p, 2], params[p, 3], params[p, 4], params[p, 5]
                    if kind == HALF_PLANE:
                        value, v0, v1, v2 = half_plane(d, x0, x1, x2, a0, a1, a2, b0, b1, b2)
                    elif kind == BOX:
                        value, v0, v1, v2 = box(d, x0, x1, x2, a0, a1, a2, b0, b1, b2)
                    else:
                        value, v0, v1, v2 = capsule(d, x0, x1, x2, a0, a1, a2, b0, b1, b2, params[p, 6], kind == CAPSULE)
                    if value < phi[j, col]:
                        phi[j, col] = value
                        normal[j, col, 0], normal[j, col, 1] = v0, v1
                        if d == 3:
                            normal[j, col, 2] = v2
        evaluations[o] += count
    return phi, normal


@kernel
def nearest(phi, normal):
    """Phi, n and the index of the nearest obstacle per point (-1 where none was evaluated)."""
    m, n_obs, d = normal.shape
    best = np.full(m, np.inf)
    n = np.zeros((m, d))
    which = np.full(m, -1)
    for j in range(m):
        for o in range(n_obs):
            if phi[j, o] < best[j]:
                best[j], which[j] = phi[j, o], o
                for q in range(d):
                    n[j, q] = normal[j, o, q]
    return best, n, which


@kernel
def signed_distance(x, offsets, kinds, params):
    """Phi, n and the index of the nearest obstacle at each row of x (no broad phase)."""
    every = np.ones((-(-len(x) // BLOCK), len(offsets) - 1), dtype=np.bool_)
    counts = np.zeros(len(offsets) - 1, dtype=np.int64)
    phi, normal = evaluate(x, every, BLOCK, offsets, kinds, params, counts, False)  # BLOCK: one compiled evaluate
    return nearest(phi, normal)


@dataclass(frozen=True)
class ShapeArrays:
    """Obstacles as arrays for the kernels: obstacle o is the union of the primitives
    offsets[o]..offsets[o+1]-1, each a kind and a row of parameters."""

    offsets: np.ndarray
    kinds: np.ndarray
    params: np.ndarray

    @classmethod
    def of(cls, obstacles) -> "ShapeArrays":
        rows = [obstacle.primitives() for obstacle in obstacles]
        offsets = np.concatenate(([0], np.cumsum([len(r) for r in rows]))).astype(np.int64)
        flat = [p for r in rows for p in r]
        kinds = np.array([k for k, _ in flat], dtype=np.int64)
        params = np.array([prm for _, prm in flat], dtype=float).reshape(len(flat), WIDTH)
        return cls(offsets, kinds, params)

    def sdist(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return signed_distance(np.ascontiguousarray(x, dtype=float), self.offsets, self.kinds, self.params)


class Obstacle:
    """Base class: a bounded or unbounded open set with a signed distance."""

    name: str = "obstacle"

    @property
    def dim(self) -> int:
        raise NotImplementedError

    def primitives(self) -> list[tuple[int, np.ndarray]]:
        """The shape as (kind, parameters) rows of the distance kernels (several for a union)."""
        raise NotImplementedError

    def sdist(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(Phi, n) at the points x (M, d)."""
        phi, normal, _ = ShapeArrays.of((self,)).sdist(x)
        return phi, normal

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounding box (may be infinite)."""
        raise NotImplementedError

    def validate(self, prefix: str) -> None:
        raise NotImplementedError


@dataclass(frozen=True)
class Disc(Obstacle):
    """The open disc (ball in 3D) of the given centre and radius."""

    center: tuple[float, ...]
    radius: float
    name: str = field(default="disc", init=False)

    @property
    def dim(self) -> int:
        return len(self.center)

    def primitives(self):
        return [(DISC, _params(self.center, (), self.radius))]

    def bounds(self):
        c = np.asarray(self.center, dtype=float)
        return c - self.radius, c + self.radius

    def validate(self, prefix):
        require_finite(f"{prefix}.center", self.center)
        require_positive(f"{prefix}.radius", self.radius)


@dataclass(frozen=True)
class HalfPlane(Obstacle):
    """The open half-plane (half-space) behind a boundary point, facing ``normal``.

    Omega = {x : normal . (x - point) < 0}: the ground is
    ``HalfPlane(point=(0, -0.1), normal=(0, 1))``.
    """

    point: tuple[float, ...]
    normal: tuple[float, ...]
    name: str = field(default="half_plane", init=False)

    @property
    def dim(self) -> int:
        return len(self.point)

    def primitives(self):
        return [(HALF_PLANE, _params(self.point, _unit(np.asarray(self.normal, dtype=float))))]

    def bounds(self):
        inf = np.full(self.dim, np.inf)
        return -inf, inf

    def validate(self, prefix):
        require_finite(f"{prefix}.point", self.point)
        require_finite(f"{prefix}.normal", self.normal)
        if len(self.normal) != len(self.point):
            raise ConfigError(f"{prefix}.normal", "has a different dimension from point", "give both with the same length")
        if np.linalg.norm(self.normal) == 0:
            raise ConfigError(f"{prefix}.normal", "is the zero vector", "give a nonzero outer normal")


@dataclass(frozen=True)
class Capsule(Obstacle):
    """All points within ``radius`` of the segment [a, b]: a branch seen side-on
    in 2D, a finite cylinder with round caps along any axis in 3D."""

    a: tuple[float, ...]
    b: tuple[float, ...]
    radius: float
    name: str = field(default="capsule", init=False)

    @property
    def dim(self) -> int:
        return len(self.a)

    def primitives(self):
        return [(CAPSULE, _params(self.a, self.b, self.radius))]

    def bounds(self):
        a, b = np.asarray(self.a, dtype=float), np.asarray(self.b, dtype=float)
        return np.minimum(a, b) - self.radius, np.maximum(a, b) + self.radius

    def validate(self, prefix):
        require_finite(f"{prefix}.a", self.a)
        require_finite(f"{prefix}.b", self.b)
        require_positive(f"{prefix}.radius", self.radius)
        if np.allclose(self.a, self.b):
            raise ConfigError(f"{prefix}.b", "equals a", "give a segment of positive length (or use a disc)")


@dataclass(frozen=True)
class Box(Obstacle):
    """The open axis-aligned box centre +- half_size (a square in 2D)."""

    center: tuple[float, ...]
    half_size: tuple[float, ...]
    name: str = field(default="box", init=False)

    @property
    def dim(self) -> int:
        return len(self.center)

    def primitives(self):
        return [(BOX, _params(self.center, self.half_size))]

    def bounds(self):
        c, h = np.asarray(self.center, dtype=float), np.asarray(self.half_size, dtype=float)
        return c - h, c + h

    def validate(self, prefix):
        require_finite(f"{prefix}.center", self.center)
        for i, h in enumerate(self.half_size):
            require_positive(f"{prefix}.half_size[{i}]", h)
        if len(self.half_size) != len(self.center):
            raise ConfigError(f"{prefix}.half_size", "has a different dimension from center", "give both with the same length")


@dataclass(frozen=True)
class Union(Obstacle):
    """The union of several shapes: Phi = min_i Phi_i (exact outside)."""

    parts: tuple[Obstacle, ...]
    name: str = field(default="union", init=False)

    @property
    def dim(self) -> int:
        return self.parts[0].dim

    def primitives(self):
        return [p for part in self.parts for p in part.primitives()]

    def bounds(self):
        los, his = zip(*(p.bounds() for p in self.parts))
        return np.min(los, axis=0), np.max(his, axis=0)

    def validate(self, prefix):
        if not self.parts:
            raise ConfigError(f"{prefix}.parts", "is empty", "give at least one shape")
        for i, p in enumerate(self.parts):
            p.validate(f"{prefix}.parts[{i}]")
            if p.dim != self.parts[0].dim:
                raise ConfigError(f"{prefix}.parts[{i}]", "has a different dimension", "use shapes of one dimension")
