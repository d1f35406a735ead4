"""Distances from points of the stem to the obstacles, with a broad phase.

The solver asks for Phi only where it can matter: within a margin of an
obstacle (delta0 for clinging, the reach of a step for the push-out).  Points
are grouped in blocks of BLOCK consecutive nodes; an obstacle whose lower bound
over a block's bounding box exceeds the margin is not evaluated for that block.
Phi is 1-Lipschitz, so a bound of it stays one, less the distance the points
moved: within a push-out the nodes' bounds go from one iterate to the next
(:func:`pairs_below`), and clinging's query at the segment middles starts from the
blocks' bounds that the last query of the same stem left (:class:`MiddleBounds`,
:func:`middles_nearest`).  ``evaluations`` counts the exact distance evaluations
per obstacle (a run's counter, :attr:`stemsolver.work.Work.distance_evaluations`,
when it is given), so tests can show that far obstacles cost nothing.  Every
query is one kernel over the obstacles' :class:`~stemsolver.shapes.kernels.ShapeArrays`.
"""
from __future__ import annotations

import math

import numpy as np

from ..geometry.vectors import segment_middles
from ..compiled.jit import kernel
from .base import Obstacle
from .kernels import BLOCK, ShapeArrays, evaluate, lower_bounds, nearest


@kernel
def block_bounds(x):
    """The bounding box [lo, hi] of each block of BLOCK consecutive points of x (nb, d each)."""
    m, d = x.shape
    nb = -(-m // BLOCK)
    lo, hi = np.empty((nb, d)), np.empty((nb, d))
    for b in range(nb):
        for q in range(d):  # one coordinate at a time, its extremes in numbers (registers)
            low = high = x[b * BLOCK, q]
            for j in range(b * BLOCK + 1, min((b + 1) * BLOCK, m)):
                low, high = min(low, x[j, q]), max(high, x[j, q])
            lo[b, q], hi[b, q] = low, high
    return lo, hi


@kernel(inline=True)
def near_bounds(lo, hi, margin, offsets, kinds, params):
    """near[b, o]: obstacle o cannot be ruled out for the block b with bounding box [lo_b, hi_b]."""
    return lower_bounds(lo, hi, offsets, kinds, params) < margin


@kernel(inline=True)
def near_blocks(x, margin, offsets, kinds, params):
    """near[b, o]: obstacle o cannot be ruled out for block b of x."""
    lo, hi = block_bounds(x)
    return near_bounds(lo, hi, margin, offsets, kinds, params)


@kernel(inline=True)
def nearest_kernel(x, margin, offsets, kinds, params, evaluations):
    """Phi and n of the nearest obstacle among those evaluated at each point (inf, 0 elsewhere),
    evaluated on the blocks that some obstacle is near."""
    m, d = x.shape
    phi, normal = evaluate(x, near_blocks(x, margin, offsets, kinds, params), np.int64(BLOCK), offsets, kinds, params,
                           evaluations, np.True_)
    return phi.reshape(m), normal.reshape(m, d)


@kernel(inline=True)
def block_move(x, last, first, end):
    """The largest coordinate change |x_jq - last_jq| over the points first..end - 1, one running maximum a
    coordinate (the maxima are exact, so the order of taking them does not matter)."""
    move_x = move_y = move_z = 0.0
    for j in range(first, end):
        move_x, move_y = max(move_x, abs(x[j, 0] - last[j, 0])), max(move_y, abs(x[j, 1] - last[j, 1]))
        if x.shape[1] == 3:
            move_z = max(move_z, abs(x[j, 2] - last[j, 2]))
    return max(max(move_x, move_y), move_z)


@kernel
def middles_nearest(M, last, least, margin, offsets, kinds, params, evaluations):
    """``nearest_kernel`` at the segment middles M (n, d), M_l = P_l + ell_l k_l / 2 of a polygon from P_0 = 0
    (:func:`~stemsolver.geometry.vectors.segment_middles`), evaluating only the blocks of BLOCK middles where an
    obstacle can be below the margin, from the bounds the last query of the same stem left: its middles ``last``
    and ``least`` (nb, n_obs), a lower bound of Phi_o over each block. Phi is 1-Lipschitz, so that bound less
    the most a middle of the block moved since (at most sqrt(d) times its largest coordinate change) bounds it
    now; a block with a middle the last query did not have (every block, ``last`` empty) takes the bound over
    its box (the broad phase of ``nearest_kernel``, whose evaluations a first query makes). Returns Phi and n of
    the nearest obstacle among those evaluated at each middle (inf and 0 where none was), exact wherever some
    Phi_o is below the margin, the middles and the blocks' new bounds (for the next query)."""
    (m, d), n_obs = M.shape, len(offsets) - 1
    nb, root_d = -(-m // BLOCK), math.sqrt(d)
    kept = min(min(m, len(last)) // BLOCK, len(least))  # the blocks whose middles were all there (a prefix)
    if len(last) >= m and len(least) >= nb:
        kept = nb  # the last block too, short or not
    bound = np.empty((nb, n_obs))
    for b in range(kept):  # the bound of each kept block, less the most one of its middles moved
        moved = block_move(M, last, b * BLOCK, min((b + 1) * BLOCK, m))
        for o in range(n_obs):
            bound[b, o] = least[b, o] - root_d * moved
    lo, hi = block_bounds(M[kept * BLOCK:])
    box = lower_bounds(lo, hi, offsets, kinds, params)
    for b in range(kept, nb):  # element by element (a slice assignment compiles a shape check's message)
        for o in range(n_obs):
            bound[b, o] = box[b - kept, o]
    index, wanted = near_points(m, bound < margin)
    phi_o, normal_o = evaluate(M[index], wanted, np.int64(BLOCK), offsets, kinds, params, evaluations, np.False_)
    nearest_phi, nearest_normal, _ = nearest(phi_o, normal_o)  # ties to the first obstacle, as the merged evaluation
    phi, normal = np.full(m, np.inf), np.zeros((m, d))
    for c in range(len(index)):
        phi[index[c]] = nearest_phi[c]
        for q in range(d):
            normal[index[c], q] = nearest_normal[c, q]
    row = 0  # the new bounds: over the evaluated middles where an obstacle was evaluated, else the old less the move
    for b in range(nb):
        first, end = b * BLOCK, min((b + 1) * BLOCK, m)
        if row < len(index) and index[row] == first:
            for o in range(n_obs):
                if wanted[row // BLOCK, o]:
                    low = np.inf
                    for c in range(row, row + end - first):
                        low = min(low, phi_o[c, o])
                    bound[b, o] = low
            row += end - first
    return phi, normal, M, bound


@kernel
def near_points(m, wanted):
    """The points of the blocks that some obstacle is near (whole blocks, in order), and wanted[b, o]
    of those blocks: the rows that ``evaluate`` then needs, so its arrays are as small as the contact."""
    nb = wanted.shape[0]
    keep = np.zeros(nb, dtype=np.bool_)
    size = 0
    for b in range(nb):
        for o in range(wanted.shape[1]):  # a loop, not wanted[b].any(): no array view per block
            keep[b] = keep[b] or wanted[b, o]
        if keep[b]:
            size += min((b + 1) * BLOCK, m) - b * BLOCK
    index = np.empty(size, dtype=np.int64)
    at = 0
    for b in np.flatnonzero(keep):
        for j in range(b * BLOCK, min((b + 1) * BLOCK, m)):
            index[at] = j
            at += 1
    return index, wanted[keep]


@kernel(inline=True)
def picked(index, phi, normal, margin, d):
    """The pairs (index[c], o) with phi[c, o] < margin of an evaluation at the points index, ordered
    by point, then obstacle: (j, o, Phi, n); a count, then the pairs, row by row (no boolean array)."""
    rows, n_obs = phi.shape
    size = 0
    for c in range(rows):
        for o in range(n_obs):
            size += phi[c, o] < margin
    at, which = np.empty(size, dtype=np.int64), np.empty(size, dtype=np.int64)
    picked_phi = np.empty(size)
    picked_normal = np.empty((size, d))
    pair = 0
    for c in range(rows):
        for o in range(n_obs):
            if phi[c, o] < margin:
                at[pair], which[pair], picked_phi[pair] = index[c], o, phi[c, o]
                for q in range(d):
                    picked_normal[pair, q] = normal[c, o, q]
                pair += 1
    return at, which, picked_phi, picked_normal


@kernel
def near_pairs(x, near, margin, offsets, kinds, params, evaluations):
    """Every pair (point j, obstacle o) with near[j // BLOCK, o] and Phi_o(x_j) < margin, ordered
    by j, then o: (j, o, Phi, n)."""
    index, wanted = near_points(len(x), near)
    phi, normal = evaluate(x[index], wanted, np.int64(BLOCK), offsets, kinds, params, evaluations, np.False_)
    return picked(index, phi, normal, margin, x.shape[1])


@kernel
def bounded_pairs(x, lo, hi, margin, offsets, kinds, params, evaluations):
    """``near_pairs`` of the broad phase (the blocks with bounding boxes [lo, hi]), with ``seen``
    (m, n_obs): a lower bound of Phi_o(x_j) for every pair, Phi itself where it was evaluated, the
    bound over the block's box elsewhere, and its least value over each block (nb, n_obs) (what
    :func:`pairs_below` starts from)."""
    m, n_obs = len(x), len(offsets) - 1
    bound = lower_bounds(lo, hi, offsets, kinds, params)
    index, wanted = near_points(m, bound < margin)
    phi, normal = evaluate(x[index], wanted, np.int64(BLOCK), offsets, kinds, params, evaluations, np.False_)
    seen, least = np.empty((m, n_obs)), np.empty((len(bound), n_obs))
    row = 0  # where block b's points start in index (which holds whole blocks, in order), if it is there
    for b in range(len(bound)):
        first, end = b * BLOCK, min((b + 1) * BLOCK, m)
        kept = row < len(index) and index[row] == first
        for o in range(n_obs):  # Phi where it was evaluated, else the block's bound; the least of either
            if kept and wanted[row // BLOCK, o]:
                low = np.inf
                for j in range(first, end):
                    value = phi[row + j - first, o]
                    seen[j, o], low = value, min(low, value)
                least[b, o] = low
            else:
                for j in range(first, end):
                    seen[j, o] = bound[b, o]
                least[b, o] = bound[b, o]
        if kept:
            row += end - first
    return picked(index, phi, normal, margin, x.shape[1]) + (seen, least)


@kernel(inline=True)
def block_near(least, b, reach):
    """Whether block b's bound of Phi is below ``reach`` for some obstacle (its points need a look)."""
    for o in range(least.shape[1]):
        if least[b, o] < reach:
            return True
    return False


@kernel
def pairs_below(x, seen, least, travel, margin, offsets, kinds, params, evaluations):
    """Every pair (point j, obstacle o) with Phi_o(x_j) < margin, ordered by j, then o, evaluating
    only the pairs that can be below the margin: Phi is 1-Lipschitz, so Phi at a point seen before,
    less the distance moved since, bounds it from below.  ``seen`` holds that Phi plus the distance
    ``travel`` the points had moved (at most) when it was seen, so seen[j, o] - travel bounds
    Phi_o(x_j) now; ``least`` is its least value over each block, so a block whose bound clears the
    margin costs nothing.  Both are updated in place where Phi is evaluated."""
    m, n_obs = seen.shape
    reach = margin + travel
    rows = 0
    for b in range(least.shape[0]):
        if block_near(least, b, reach):
            for j in range(b * BLOCK, min((b + 1) * BLOCK, m)):
                for o in range(n_obs):
                    if seen[j, o] < reach:
                        rows += 1
                        break
    index = np.empty(rows, dtype=np.int64)
    wanted = np.zeros((rows, n_obs), dtype=np.bool_)
    at = 0
    for b in range(least.shape[0]):
        if block_near(least, b, reach):
            for j in range(b * BLOCK, min((b + 1) * BLOCK, m)):
                hit = False
                for o in range(n_obs):
                    if seen[j, o] < reach:
                        wanted[at, o] = hit = True
                if hit:
                    index[at] = j
                    at += 1
    phi, normal = evaluate(x[index], wanted, np.int64(1), offsets, kinds, params, evaluations, np.False_)
    for c in range(rows):
        for o in range(n_obs):
            if wanted[c, o]:
                seen[index[c], o] = phi[c, o] + travel
                least[index[c] // BLOCK, o] = np.inf  # recomputed below from the block's points
    for c in range(rows):
        b = index[c] // BLOCK
        for o in range(n_obs):
            if least[b, o] == np.inf:
                for j in range(b * BLOCK, min((b + 1) * BLOCK, m)):
                    least[b, o] = min(least[b, o], seen[j, o])
    return picked(index, phi, normal, margin, x.shape[1])


@kernel
def pairs_kernel(x, margin, offsets, kinds, params, evaluations):
    """Every pair (point j, obstacle o) with Phi_o(x_j) < margin, ordered by j, then o."""
    return near_pairs(x, near_blocks(x, margin, offsets, kinds, params), margin, offsets, kinds, params, evaluations)


class MiddleBounds:
    """What a clinging query leaves for the next one on the same stem: the segment middles it was made
    at and a lower bound of Phi_o over each block of them (:func:`middles_nearest`); none before the
    first."""

    def __init__(self, dim: int, obstacles: int):
        self.middles, self.least = np.zeros((0, dim)), np.zeros((0, obstacles))


class DistanceField:
    """Signed distance to the union of the scene's obstacles, queried near them."""

    def __init__(self, obstacles: tuple[Obstacle, ...], evaluations: np.ndarray | None = None):
        self.obstacles = tuple(obstacles)
        self.shapes = ShapeArrays.of(self.obstacles)
        self.evaluations = np.zeros(len(self.obstacles), dtype=np.int64) if evaluations is None else evaluations
        #: The obstacles as the kernels take them: (offsets, kinds, params) of the shapes and the counter of
        #: distance evaluations per obstacle (written by the kernels).
        self.kernel_shapes = self.shapes.offsets, self.shapes.kinds, self.shapes.params, self.evaluations

    def _args(self, x: np.ndarray, margin: float):
        s = self.shapes
        return np.ascontiguousarray(x, dtype=float), float(margin), s.offsets, s.kinds, s.params, self.evaluations

    def query(self, x: np.ndarray, margin: float) -> tuple[np.ndarray, np.ndarray]:
        """Phi of the nearest obstacle and its gradient n at each point of x.

        Where every obstacle is provably farther than ``margin`` the point gets
        Phi = +inf and n = 0.
        """
        if len(x) == 0 or not self.obstacles:
            return np.full(len(x), np.inf), np.zeros_like(x)
        return nearest_kernel(*self._args(x, margin))

    def at_middles(self, k: np.ndarray, ell: np.ndarray, margin: float,
                   bounds: MiddleBounds | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``query`` at the segment middles of the polygon with tangents k and lengths ell from the
        root P_0 = 0: the points where clinging (PSD2) is evaluated.  With ``bounds``, those of the
        last query of the same stem (:class:`MiddleBounds`, updated here), only the pairs that can
        have come below the margin since are evaluated (:func:`middles_nearest`); the values below
        the margin are the same."""
        s, bounds = self.shapes, MiddleBounds(k.shape[1], len(self.obstacles)) if bounds is None else bounds
        phi, normal, bounds.middles, bounds.least = middles_nearest(
            segment_middles(k, ell), bounds.middles, bounds.least, float(margin), s.offsets, s.kinds, s.params,
            self.evaluations)
        return phi, normal

    def near(self, x: np.ndarray, margin: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Every pair (point, obstacle) with Phi_i(x_j) < margin: point index j, obstacle i, Phi_i, n_i.

        A point near two obstacles (two discs that overlap, a gap between two
        shapes) gives two pairs, one constraint for each boundary; the pairs are
        sorted by point index.
        """
        if len(x) == 0 or not self.obstacles:
            return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64), np.zeros(0), np.zeros((0, x.shape[1]))
        return pairs_kernel(*self._args(x, margin))

    def sdist(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Phi, n and the obstacle index at every point (no broad phase, not counted)."""
        return self.shapes.sdist(x)
