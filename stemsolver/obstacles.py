"""Obstacles Omega with their signed distance Phi (sdist) and outer unit normal.

Every shape works in the plane and in space (the dimension is the length of its
points): a disc (a ball in 3D), a half-plane (half-space: ground, wall), a
capsule (a branch: all points within ``radius`` of a segment), an axis-aligned
box (a square: corners, a discontinuous normal) and a union of shapes.

``sdist(x)`` returns ``(Phi, n)`` for an array of points ``x`` of shape (M, d):
Phi > 0 outside, Phi < 0 inside, and ``n = grad Phi``, the outer normal of the
nearest boundary point.  ``lower_bound(lo, hi)`` bounds Phi from below over a
box of points, which is what the broad phase of :mod:`stemsolver.contact` needs
to skip far obstacles without evaluating a distance.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import ConfigError, require_finite, require_positive


def _unit(v: np.ndarray) -> np.ndarray:
    norm = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(norm > 0, norm, 1.0)


def _box_gap(lo: np.ndarray, hi: np.ndarray, blo: np.ndarray, bhi: np.ndarray) -> np.ndarray:
    """Euclidean distance between boxes [lo, hi] (rows) and the box [blo, bhi]."""
    gap = np.maximum(np.maximum(blo - hi, lo - bhi), 0.0)
    return np.linalg.norm(gap, axis=-1)


class Obstacle:
    """Base class: a bounded or unbounded open set with a signed distance."""

    name: str = "obstacle"

    @property
    def dim(self) -> int:
        raise NotImplementedError

    def sdist(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        raise NotImplementedError

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounding box (may be infinite)."""
        raise NotImplementedError

    def lower_bound(self, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """A lower bound of Phi over each box [lo_b, hi_b] (rows of lo, hi)."""
        blo, bhi = self.bounds()
        return _box_gap(lo, hi, blo, bhi)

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

    def sdist(self, x):
        d = x - np.asarray(self.center, dtype=float)
        r = np.linalg.norm(d, axis=-1)
        return r - self.radius, _unit(d)

    def bounds(self):
        c = np.asarray(self.center, dtype=float)
        return c - self.radius, c + self.radius

    def lower_bound(self, lo, hi):
        c = np.asarray(self.center, dtype=float)
        return _box_gap(lo, hi, c, c) - self.radius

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

    def _n(self):
        return _unit(np.asarray(self.normal, dtype=float))

    def sdist(self, x):
        n = self._n()
        return (x - np.asarray(self.point, dtype=float)) @ n, np.broadcast_to(n, x.shape)

    def bounds(self):
        inf = np.full(self.dim, np.inf)
        return -inf, inf

    def lower_bound(self, lo, hi):
        n = self._n()
        corner = np.where(n >= 0, lo, hi)  # the corner deepest along -n
        return (corner - np.asarray(self.point, dtype=float)) @ n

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

    def sdist(self, x):
        a, b = np.asarray(self.a, dtype=float), np.asarray(self.b, dtype=float)
        ab = b - a
        tau = np.clip(((x - a) @ ab) / (ab @ ab), 0.0, 1.0)
        d = x - (a + tau[:, None] * ab)
        return np.linalg.norm(d, axis=-1) - self.radius, _unit(d)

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

    def sdist(self, x):
        c, h = np.asarray(self.center, dtype=float), np.asarray(self.half_size, dtype=float)
        q = np.abs(x - c) - h
        outside = np.linalg.norm(np.maximum(q, 0.0), axis=-1)
        inside = np.minimum(q.max(axis=-1), 0.0)
        sgn = np.where(x - c >= 0, 1.0, -1.0)
        # outside: gradient of the distance to the nearest boundary point
        n_out = _unit(np.maximum(q, 0.0) * sgn)
        # inside: the face of least depth
        face = np.argmax(q, axis=-1)
        n_in = np.zeros_like(x)
        n_in[np.arange(len(x)), face] = sgn[np.arange(len(x)), face]
        is_out = (q > 0).any(axis=-1)
        return outside + inside, np.where(is_out[:, None], n_out, n_in)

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

    def sdist(self, x):
        phis, normals = zip(*(p.sdist(x) for p in self.parts))
        phi = np.stack(phis)
        nearest = np.argmin(phi, axis=0)
        cols = np.arange(len(x))
        return phi[nearest, cols], np.stack(normals)[nearest, cols]

    def bounds(self):
        los, his = zip(*(p.bounds() for p in self.parts))
        return np.min(los, axis=0), np.max(his, axis=0)

    def lower_bound(self, lo, hi):
        return np.min([p.lower_bound(lo, hi) for p in self.parts], axis=0)

    def validate(self, prefix):
        if not self.parts:
            raise ConfigError(f"{prefix}.parts", "is empty", "give at least one shape")
        for i, p in enumerate(self.parts):
            p.validate(f"{prefix}.parts[{i}]")
            if p.dim != self.parts[0].dim:
                raise ConfigError(f"{prefix}.parts[{i}]", "has a different dimension", "use shapes of one dimension")
