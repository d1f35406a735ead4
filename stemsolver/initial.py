"""Initial stems P(t0, .) on the arc-length grid, with P(t0, 0) = 0 (iP).

A stem is a chain of segments of parameter length ``ds`` (the last one may be
shorter) with one unit tangent each.  Tangents are taken at segment midpoints,
so the polygon is a second-order approximation of the curve.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .errors import ConfigError, require_finite, require_positive

FINE_SAMPLES = 20001


def segment_params(length: float, ds: float) -> np.ndarray:
    """Parameter lengths of the segments covering [0, length]: ds, ..., ds, rest."""
    n = max(int(np.ceil(length / ds - 1e-9)), 1)
    h = np.full(n, ds)
    h[-1] = length - (n - 1) * ds
    return h


@dataclass(frozen=True)
class StraightStem:
    """A straight initial stem of the given length along ``direction``."""

    length: float
    direction: tuple[float, ...]

    @property
    def dim(self) -> int:
        return len(self.direction)

    def validate(self, prefix: str) -> None:
        require_positive(f"{prefix}.length", self.length)
        require_finite(f"{prefix}.direction", self.direction)
        if np.linalg.norm(self.direction) == 0:
            raise ConfigError(f"{prefix}.direction", "is the zero vector", "give the direction of the stem")

    def arc_length(self) -> float:
        return self.length

    def discretize(self, ds: float) -> tuple[np.ndarray, np.ndarray]:
        """Unit tangents (n, d) and parameter lengths (n,) of the segments."""
        h = segment_params(self.length, ds)
        k = np.asarray(self.direction, dtype=float)
        return np.tile(k / np.linalg.norm(k), (len(h), 1)), h

    def sample(self) -> np.ndarray:
        k = np.asarray(self.direction, dtype=float)
        return np.linspace(0, 1, 201)[:, None] * self.length * k / np.linalg.norm(k)


@dataclass(frozen=True)
class CurveStem:
    """A parametric initial curve u -> x(u), u in [u0, u1], with x(u0) = 0,
    re-parameterised by arc length.  ``curve`` maps an array of u (M,) to
    points (M, d)."""

    curve: Callable[[np.ndarray], np.ndarray]
    u0: float
    u1: float

    @property
    def dim(self) -> int:
        return self.curve(np.array([self.u0])).shape[-1]

    def validate(self, prefix: str) -> None:
        require_finite(f"{prefix}.u0", self.u0)
        require_finite(f"{prefix}.u1", self.u1)
        if not self.u1 > self.u0:
            raise ConfigError(f"{prefix}.u1", f"{self.u1} <= u0 = {self.u0}", "give an interval with u1 > u0")
        x = self.sample()
        if not np.all(np.isfinite(x)):
            raise ConfigError(prefix, "the curve has non-finite points", "check its coefficients")
        if np.linalg.norm(x[0]) > 1e-9:
            raise ConfigError(prefix, f"starts at {x[0].tolist()}, not at the root", "the stem must start at P(t,0) = 0")

    def sample(self) -> np.ndarray:
        return self.curve(np.linspace(self.u0, self.u1, FINE_SAMPLES))

    def _arc(self) -> tuple[np.ndarray, np.ndarray]:
        u = np.linspace(self.u0, self.u1, FINE_SAMPLES)
        x = self.curve(u)
        s = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(x, axis=0), axis=1))))
        return u, s

    def arc_length(self) -> float:
        return float(self._arc()[1][-1])

    def discretize(self, ds: float) -> tuple[np.ndarray, np.ndarray]:
        u, s = self._arc()
        h = segment_params(s[-1], ds)
        mid = np.cumsum(h) - h / 2
        um = np.interp(mid, s, u)
        du = 1e-6 * (self.u1 - self.u0)
        tangent = self.curve(um + du) - self.curve(um - du)
        return tangent / np.linalg.norm(tangent, axis=1, keepdims=True), h
