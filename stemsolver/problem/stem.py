"""The discrete stem: piecewise-constant unit tangents on the arc-length grid.

Cells born during [s, s + ds] form one segment with tangent k_i.  The grown part
[0, t] has n segments of parameter length h_i = ds (the tip segment may be
shorter); beyond the tip the curve is continued straight along k_ext (Pex), the
tangent at the tip: that of the initial curve (ic4) at the start, given by the
initial stem or estimated from the polygon (:func:`polygon_tip`).
Physical segment lengths follow (PP) exactly for piecewise-constant tangents:
ell_i = int_{s_i}^{s_i + h_i} (1 - e^{-alpha (t - sigma)}) d sigma, = h_i when
alpha = inf.  Positions are cumulative sums: P_0 = 0, P_{i+1} = P_i + ell_i k_i.
"""
from __future__ import annotations

import copy
import math
from collections import namedtuple

import numpy as np

from ..geometry.vectors import node_sums, segment_middles
from .initial import cell_lengths, segment_count, segment_param, segment_params
from ..compiled.jit import kernel


@kernel
def birth(i, h_i, ds):
    """sigma_i = s_i + h_i / 2, s_i = i ds: the birth parameter of segment i's middle cell."""
    return i * ds + h_i / 2


@kernel
def births(h, ds):
    """sigma_i of each segment (:func:`birth`)."""
    sigma = np.empty(len(h))
    for i in range(len(h)):
        sigma[i] = birth(i, h[i], ds)
    return sigma


@kernel
def ages(h, ds, t):
    """t - sigma_i at each segment's middle cell (:func:`birth`) at time t."""
    age = np.empty(len(h))
    for i in range(len(h)):
        age[i] = t - birth(i, h[i], ds)
    return age


@kernel
def grown_params(t, ds):
    """The parameter lengths h of the stem grown to time t (:func:`~stemsolver.problem.initial.segment_params`)
    and the ages of their middles at t (:func:`ages`)."""
    h = segment_params(t, ds)
    return h, ages(h, ds, t)


@kernel
def grown(k, k_ext, t, ds):
    """The tangents and parameter lengths at time t of a stem whose tip continues along k_ext
    (Pex): the segments of [0, t], the new ones along k_ext (k itself when there is none)."""
    h = segment_params(t, ds)
    n, d = k.shape
    if len(h) == n:
        return k, h
    out = np.empty((len(h), d))
    for i in range(len(h)):
        for q in range(d):
            out[i, q] = k[i, q] if i < n else k_ext[q]
    return out, h


#: The grid of a state at time t: the parameter lengths h of its segments, the ages t - sigma of their
#: middles (:func:`births`) and their physical lengths ell (PP).
Grid = namedtuple("Grid", ("t", "h", "age", "lengths"))


def grid_of(h: np.ndarray, ds: float, t: float, alpha: float) -> Grid:
    """The :data:`Grid` at time t of the segments of parameter lengths h born from s_i = i ds."""
    return Grid(t, h, ages(h, ds, t), cell_lengths(h, ds, t, alpha))


def grid_at(t: float, ds: float, alpha: float) -> Grid:
    """The :data:`Grid` of the stem grown to time t (segments ds, ..., ds, rest): the grid of the
    states a step reaches, which depends on their time only."""
    t = float(t)
    h, age = grown_params(t, float(ds))
    return Grid(t, h, age, cell_lengths(h, ds, t, alpha))


@kernel
def grown_schedule(times, ds):
    """The grids of the stem grown to each of ``times`` (:func:`grown_params`), concatenated: the parameter
    lengths h, the ages of their middles, and the offsets of each time's segments."""
    offsets = np.zeros(len(times) + 1, dtype=np.int64)
    for g in range(len(times)):
        offsets[g + 1] = offsets[g] + segment_count(times[g], ds)
    h, age = np.empty(offsets[-1]), np.empty(offsets[-1])
    for g in range(len(times)):  # segment_params and ages of grown_params, segment by segment
        a, n, t = offsets[g], offsets[g + 1] - offsets[g], times[g]
        for i in range(n - 1):  # the segments before the last, of parameter length ds: a loop without a branch
            h[a + i], age[a + i] = ds, t - birth(i, ds, ds)
        rest = segment_param(n - 1, n, t, ds)
        h[a + n - 1], age[a + n - 1] = rest, t - birth(n - 1, rest, ds)
    return h, age, offsets


def grids_at(times: np.ndarray, ds: float, alpha: float) -> tuple:
    """The :data:`Grid` parts of the stem grown to each of ``times`` (:func:`grid_at`), concatenated: h,
    ages and lengths ell (element by element the numbers of :func:`grid_at`), with the offsets of each
    time's segments."""
    h, age, offsets = grown_schedule(times, float(ds))
    if math.isinf(alpha):
        return h, age, cell_lengths(h, ds, 0.0, alpha), offsets
    sizes = np.diff(offsets)
    index = np.arange(offsets[-1]) - np.repeat(offsets[:-1], sizes)  # the i of each segment in its grid
    return h, age, cell_lengths(h, ds, np.repeat(times, sizes), alpha, index), offsets


def decay_of(age: np.ndarray, beta: float) -> np.ndarray:
    """e^{-beta age}: numpy's exp over the whole array (a compiled loop would take the C library's exp
    segment by segment, several times slower), in the array of the product."""
    decay = np.multiply(age, -beta)
    return np.exp(decay, out=decay)


def polygon_tip(k: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """The unit tangent at the tip of the curve whose tangents at the segment middles are k, by
    the second-order one-sided estimate: the line through the last two middles (at physical arc
    length L - ell_n / 2 and L - ell_n - ell_{n-1} / 2) evaluated at the tip L, normalised.  It is
    k_n on a straight end and for a single segment."""
    if len(k) < 2:
        return k[-1].copy()
    tip = k[-1] + (k[-1] - k[-2]) * lengths[-1] / (lengths[-1] + lengths[-2])
    return tip / np.linalg.norm(tip)


class Stem:
    """State of the stem at time t: tangents k (n, d), extension k_ext (d,), the direction of the
    cells grown after the tip (Pex); None: the polygon's tip tangent (:func:`polygon_tip`)."""

    def __init__(self, k: np.ndarray, h: np.ndarray, ds: float, alpha: float = math.inf,
                 k_ext: np.ndarray | None = None):
        self.k = np.array(k, dtype=float)
        self.ds = ds
        self.alpha = alpha
        self.t = float(np.sum(h))
        self.h = np.array(h, dtype=float)
        self._at: Grid | None = None
        self._decay = None, None, None  # (grid, beta, e^{-beta age}) of the last call of decay
        self.k_ext = polygon_tip(self.k, self.lengths) if k_ext is None else np.array(k_ext, dtype=float)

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
        return births(self.h, self.ds)

    def _grid(self) -> tuple:
        """(t, h, age, lengths), kept until t or h is reassigned."""
        at = self._at
        if at is None or at.t != self.t or at.h is not self.h:
            at = self._at = grid_of(self.h, self.ds, self.t, self.alpha)
        return at

    @property
    def age(self) -> np.ndarray:
        """t - sigma at the segment midpoints."""
        return self._grid()[2]

    @property
    def lengths(self) -> np.ndarray:
        """Physical segment lengths ell_i from (PP)."""
        return self._grid()[3]

    def decay(self, beta: float) -> np.ndarray:
        """e^{-beta (t - sigma)} at the segment midpoints (:func:`decay_of`): the weights of Psi (PSD) and,
        inverted, of the energy (E3), kept with the grid for the last beta."""
        at = self._grid()
        if self._decay[0] is not at or self._decay[1] != beta:
            self._decay = at, beta, decay_of(at[2], beta)
        return self._decay[2]

    def nodes(self) -> np.ndarray:
        """P at the segment ends: (n + 1, d), P_0 = 0, P_n the tip P(t, t)."""
        return node_sums(self.k, self.lengths)

    def midpoints(self) -> np.ndarray:
        """P at the segment midpoints: (n, d)."""
        return segment_middles(self.k, self.lengths)

    def with_tangents(self, k: np.ndarray) -> "Stem":
        """The same stem with the tangents k (the arrays are shared, never written in place)."""
        other = copy.copy(self)
        other.k = k
        return other

    def step_to(self, k: np.ndarray, k_ext: np.ndarray, grid: Grid, decay: tuple | None = None) -> None:
        """The state a compiled step reached: the tangents k and extension k_ext on ``grid`` (its time t and
        parameter lengths h), with ``decay`` = (beta, e^{-beta age}) on it if it was made."""
        self.k, self.k_ext, self.t, self.h, self._at = k, k_ext, grid.t, grid.h, grid
        if decay is not None:
            self._decay = (grid,) + tuple(decay)

    def grow(self, t: float) -> None:
        """Advance the tip to time t: new cells continue the tip direction (Pex)."""
        self.k, self.h = grown(self.k, self.k_ext, float(t), float(self.ds))
        self.t = t
