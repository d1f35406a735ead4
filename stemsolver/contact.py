"""Distances from points of the stem to the obstacles, with a broad phase.

The solver asks for Phi only where it can matter: within a margin of an
obstacle (delta0 for clinging, the reach of a step for the push-out).  Points
are grouped in blocks of consecutive nodes; an obstacle whose lower bound over
a block's bounding box exceeds the margin is not evaluated for that block.
``evaluations`` counts the exact distance evaluations per obstacle, so tests
can show that far obstacles cost nothing.
"""
from __future__ import annotations

import numpy as np

from .obstacles import Obstacle

BLOCK = 32


class DistanceField:
    """Signed distance to the union of the scene's obstacles, queried near them."""

    def __init__(self, obstacles: tuple[Obstacle, ...], broad_phase: bool = True):
        self.obstacles = tuple(obstacles)
        self.broad_phase = broad_phase
        self.evaluations = np.zeros(len(self.obstacles), dtype=np.int64)

    def _evaluate(self, x: np.ndarray, margin: float):
        """(i, idx, Phi_i, n_i) per obstacle i at the points idx the broad phase cannot rule out."""
        m, dim = x.shape
        if m == 0:
            return
        if self.broad_phase:
            nb = -(-m // BLOCK)
            padded = np.concatenate((x, np.repeat(x[-1:], nb * BLOCK - m, axis=0))).reshape(nb, BLOCK, dim)
            lo, hi = padded.min(axis=1), padded.max(axis=1)
        for i, obstacle in enumerate(self.obstacles):
            if self.broad_phase:
                near = np.flatnonzero(obstacle.lower_bound(lo, hi) < margin)
                if near.size == 0:
                    continue
                idx = (near[:, None] * BLOCK + np.arange(BLOCK)).ravel()
                idx = idx[idx < m]
            else:
                idx = np.arange(m)
            self.evaluations[i] += idx.size
            yield (i, idx, *obstacle.sdist(x[idx]))

    def query(self, x: np.ndarray, margin: float) -> tuple[np.ndarray, np.ndarray]:
        """Phi of the nearest obstacle and its gradient n at each point of x.

        Where every obstacle is provably farther than ``margin`` the point gets
        Phi = +inf and n = 0.
        """
        phi = np.full(len(x), np.inf)
        normal = np.zeros_like(x)
        for _, idx, p, n in self._evaluate(x, margin):
            closer = p < phi[idx]
            sel = idx[closer]
            phi[sel], normal[sel] = p[closer], n[closer]
        return phi, normal

    def near(self, x: np.ndarray, margin: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Every pair (point, obstacle) with Phi_i(x_j) < margin: point index j, obstacle i, Phi_i, n_i.

        A point near two obstacles (two discs that overlap, a gap between two
        shapes) gives two pairs, one constraint for each boundary; the pairs are
        sorted by point index.
        """
        found = [(idx[p < margin], np.full(np.count_nonzero(p < margin), i), p[p < margin], n[p < margin])
                 for i, idx, p, n in self._evaluate(x, margin)]
        if not found:
            return np.zeros(0, dtype=int), np.zeros(0, dtype=int), np.zeros(0), np.zeros((0, x.shape[1]))
        at, which, phi, normal = (np.concatenate(parts) for parts in zip(*found))
        order = np.argsort(at, kind="stable")
        return at[order], which[order], phi[order], normal[order]

    def sdist(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Phi, n and the obstacle index at every point (no broad phase, not counted)."""
        phi = np.full(len(x), np.inf)
        normal = np.zeros_like(x)
        which = np.full(len(x), -1)
        for i, obstacle in enumerate(self.obstacles):
            p, n = obstacle.sdist(x)
            closer = p < phi
            phi[closer], normal[closer], which[closer] = p[closer], n[closer], i
        return phi, normal, which
