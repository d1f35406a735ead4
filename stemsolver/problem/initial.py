"""Initial stems P(t0, .) on the arc-length grid, with P(t0, 0) = 0 (iP).

A stem is a chain of segments of parameter length ``ds`` (the last one may be
shorter) with one unit tangent each.  Tangents are taken at segment midpoints,
so the polygon is a second-order approximation of the curve.

The given shape is the physical stem.  With finite alpha the cells born during
[s, s + ds] are only (1 - e^{-alpha (t - s)}) ds long (dL), (PP), so the stem of
physical length L was grown during [0, t0] with L(t0) = t0 - (1 - e^{-alpha t0})/alpha
(L), and each segment's tangent is taken at the middle of its physical length:
the (PP) positions then follow the given curve.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import math

import numpy as np

from ..geometry.curves import arc_length
from ..errors import ConfigError, require_finite, require_positive
from ..compiled.jit import kernel

FINE_SAMPLES = 20001
TIP_STEP = 1e-5  # du / (u1 - u0) of the tip tangent's difference: truncation ~ du^2, rounding ~ eps / du


@kernel
def segment_count(length, ds):
    """The number of segments covering [0, length]: ds, ..., ds, rest (at least one)."""
    return max(int(np.ceil(length / ds - 1e-9)), 1)


@kernel
def segment_param(i, n, length, ds):
    """The parameter length of segment i of the n covering [0, length]: ds, or the rest for the last."""
    return ds if i < n - 1 else length - (n - 1) * ds


@kernel
def segment_params(length, ds):
    """Parameter lengths of the segments covering [0, length]: ds, ..., ds, rest."""
    n = segment_count(length, ds)
    h = np.empty(n)
    for i in range(n):
        h[i] = segment_param(i, n, length, ds)
    return h


def cell_lengths(h: np.ndarray, ds: float, t, alpha: float, index: np.ndarray | None = None) -> np.ndarray:
    """Physical lengths (PP) at time t of segments of parameter lengths h born from s_i = i ds:
    ell_i = int_{s_i}^{s_i + h_i} (1 - e^{-alpha (t - sigma)}) d sigma, = h_i when alpha = inf.  ``t`` and
    ``index`` (the i of each segment, by default 0, 1, ...) may also be arrays, a time and an i per
    segment: the grids of several times concatenated, element by element the same numbers."""
    if math.isinf(alpha):
        return h
    end_age = t - ((np.arange(len(h)) if index is None else index) * ds + h)
    return h - np.exp(-alpha * end_age) * -np.expm1(-alpha * h) / alpha


def birth_time(length: float, alpha: float) -> float:
    """The time t0 at which a stem grown from t = 0 has the physical length ``length``:
    L(t0) = t0 - (1 - e^{-alpha t0}) / alpha (L); t0 = length when alpha = inf."""
    if math.isinf(alpha):
        return length
    from scipy.optimize import brentq  # only for finite alpha: scipy.optimize is slow to import (benchmarks/ARCHIVE.md, *Start-up of a warm run*)

    return brentq(lambda t: t + math.expm1(-alpha * t) / alpha - length, length, length + 1 / alpha,
                  xtol=1e-15, rtol=4 * np.finfo(float).eps)


class InitialStem:
    """What every initial stem gives: its physical length, and the time it was grown in."""

    def arc_length(self) -> float:
        raise NotImplementedError

    def birth_time(self, alpha: float) -> float:
        """t0 of (L) for this stem's length: the grown part is [0, t0]."""
        return birth_time(self.arc_length(), alpha)

    def tip_tangent(self) -> np.ndarray:
        """The unit tangent at the tip, the direction of the cells grown after t0 (ic4), (Pex)."""
        raise NotImplementedError


@dataclass(frozen=True)
class StraightStem(InitialStem):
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

    def discretize(self, ds: float, alpha: float = math.inf) -> tuple[np.ndarray, np.ndarray]:
        """Unit tangents (n, d) and parameter lengths (n,) of the segments of [0, t0]."""
        h = segment_params(self.birth_time(alpha), ds)
        k = np.asarray(self.direction, dtype=float)
        return np.tile(k / np.linalg.norm(k), (len(h), 1)), h

    def tip_tangent(self) -> np.ndarray:
        k = np.asarray(self.direction, dtype=float)
        return k / np.linalg.norm(k)

    def sample(self) -> np.ndarray:
        k = np.asarray(self.direction, dtype=float)
        return np.linspace(0, 1, 201)[:, None] * self.length * k / np.linalg.norm(k)


@dataclass(frozen=True)
class CurveStem(InitialStem):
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
        return u, arc_length(x)

    def arc_length(self) -> float:
        return float(self._arc()[1][-1])

    def tip_tangent(self) -> np.ndarray:
        """x'(u1) / |x'(u1)| of (ic4), by the second-order one-sided difference
        (3 x(u1) - 4 x(u1 - du) + x(u1 - 2 du)) / (2 du): the curve is not asked beyond u1."""
        du = TIP_STEP * (self.u1 - self.u0)
        x = self.curve(self.u1 - du * np.arange(3.0))
        tangent = 3 * x[0] - 4 * x[1] + x[2]
        return tangent / np.linalg.norm(tangent)

    def discretize(self, ds: float, alpha: float = math.inf) -> tuple[np.ndarray, np.ndarray]:
        """Unit tangents (n, d) and parameter lengths (n,) of the segments of [0, t0].

        Each tangent is taken at the middle of its segment's cells: of the physical length (PP)
        of a whole segment, and for a last segment shorter than ds, which the growth completes,
        at the middle of the whole segment on the curve continued along its tip tangent (ic4):
        the cells after t0 count with their parameter length ds - h_n."""
        u, s = self._arc()
        t0 = birth_time(s[-1], alpha)
        h = segment_params(t0, ds)
        ell = cell_lengths(h, ds, t0, alpha)
        mid = np.cumsum(ell) - (ell - (ds - h)) / 2
        inside = mid < s[-1]
        um = np.interp(mid[inside], s, u)
        du = 1e-6 * (self.u1 - self.u0)
        tangent = self.curve(um + du) - self.curve(um - du)
        k = np.empty((len(h), self.dim))
        k[inside] = tangent / np.linalg.norm(tangent, axis=1, keepdims=True)
        k[~inside] = self.tip_tangent()
        return k, h
