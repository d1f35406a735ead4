"""The discrete stem: piecewise-constant unit tangents on the arc-length grid.

Cells born during [s, s + ds] form one segment with tangent k_i.  The grown part
[0, t] has n segments of parameter length h_i = ds (the tip segment may be
shorter); beyond the tip the curve is continued straight along k_ext (Pex).
Physical segment lengths follow (PP) exactly for piecewise-constant tangents:
ell_i = int_{s_i}^{s_i + h_i} (1 - e^{-alpha (t - sigma)}) d sigma, = h_i when
alpha = inf.  Positions are cumulative sums: P_0 = 0, P_{i+1} = P_i + ell_i k_i.
"""
from __future__ import annotations

import copy
import math

import numpy as np

from .geometry import node_sums, segment_middles
from .initial import cell_lengths, segment_params


class Stem:
    """State of the stem at time t: tangents k (n, d), extension k_ext (d,)."""

    def __init__(self, k: np.ndarray, h: np.ndarray, ds: float, alpha: float = math.inf):
        self.k = np.array(k, dtype=float)
        self.k_ext = self.k[-1].copy()
        self.ds = ds
        self.alpha = alpha
        self.t = float(np.sum(h))
        self.h = np.array(h, dtype=float)
        self._age = None, None, None

    @property
    def n(self) -> int:
        return len(self.h)

    @property
    def dim(self) -> int:
        return self.k.shape[1]

    @property
    def start(self) -> np.ndarray:
        """Birth parameter of each segment's first cell."""
        return np.arange(self.n) * self.ds

    @property
    def sigma(self) -> np.ndarray:
        """Birth parameter of each segment's middle cell."""
        return self.start + self.h / 2

    @property
    def age(self) -> np.ndarray:
        """t - sigma at the segment midpoints (kept until t or h is reassigned)."""
        t, h, _ = self._age
        if t != self.t or h is not self.h:
            self._age = self.t, self.h, self.t - self.sigma
        return self._age[2]

    @property
    def lengths(self) -> np.ndarray:
        """Physical segment lengths ell_i from (PP)."""
        return cell_lengths(self.h, self.ds, self.t, self.alpha)

    def nodes(self) -> np.ndarray:
        """P at the segment ends: (n + 1, d), P_0 = 0, P_n the tip P(t, t)."""
        return node_sums(self.k, self.lengths)

    def midpoints(self, nodes: np.ndarray) -> np.ndarray:
        """P at the segment midpoints, given the nodes."""
        return segment_middles(nodes, self.lengths, self.k)

    def with_tangents(self, k: np.ndarray) -> "Stem":
        """The same stem with the tangents k (the arrays are shared, never written in place)."""
        other = copy.copy(self)
        other.k = k
        return other

    def grow(self, t: float) -> None:
        """Advance the tip to time t: new cells continue the tip direction (Pex)."""
        h = segment_params(t, self.ds)
        new = len(h) - self.n
        if new > 0:
            self.k = np.concatenate((self.k, np.tile(self.k_ext, (new, 1))))
        self.h, self.t = h, t
