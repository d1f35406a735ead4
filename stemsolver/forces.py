"""The regular part Psi of the growth law, (PSD) and (PSD2), on each segment.

Psi(t, sigma) = (1 - e^{-alpha (t - sigma)}) e^{-beta (t - sigma)}
                ( kappa (k x e3) + grad psi(P) x k ),

evaluated at the segment midpoints.  The elongation factor is already in the
physical lengths ell of :class:`stemsolver.stem.Stem`, so Psi h = Psi_0 ell with
Psi_0 the bracket times the stiffness factor.  Gravity is evaluated only when
kappa != 0, clinging only for vines and only at points within delta0 of an
obstacle (grad psi vanishes elsewhere); ``psi_evaluations`` counts the points
where grad psi was computed, ``seconds`` the wall time of each effect.
"""
from __future__ import annotations

import time

import numpy as np

from .contact import DistanceField
from .geometry import cross, up
from .model import Model
from .stem import Stem


class GrowthField:
    """Psi of (PSD2) integrated against d sigma: returns Psi_l * h_l per segment."""

    def __init__(self, model: Model, effects: frozenset[str], field: DistanceField, dim: int):
        self.model = model
        self.gravity = "gravity" in effects
        self.clinging = model.clinging if "clinging" in effects else None
        self.field = field
        self.e3 = up(dim)
        self.psi_evaluations = 0
        self.seconds = {"gravity": 0.0, "clinging": 0.0}

    @property
    def active(self) -> bool:
        return self.gravity or self.clinging is not None

    def weighted(self, stem: Stem, nodes: np.ndarray) -> np.ndarray:
        """Psi_l ell_l-weighted per segment, shape (n,) in 2D and (n, 3) in 3D."""
        k = stem.k
        shape = k.shape[:1] if stem.dim == 2 else k.shape
        bracket = np.zeros(shape)
        if self.gravity:
            clock = time.perf_counter()
            bracket += self.model.kappa * cross(k, self.e3)
            self.seconds["gravity"] += time.perf_counter() - clock
        if self.clinging is not None:
            clock = time.perf_counter()
            mid = stem.midpoints(nodes)
            d, n = self.field.query(mid, self.clinging.delta0)
            near = np.flatnonzero(d < self.clinging.delta0)
            self.psi_evaluations += near.size
            grad = self.clinging.eta_prime(np.maximum(d[near], 0.0))[:, None] * n[near]
            bracket[near] += cross(grad, k[near])
            self.seconds["clinging"] += time.perf_counter() - clock
        weight = np.exp(-self.model.beta * stem.age) * stem.lengths
        return bracket * (weight if stem.dim == 2 else weight[:, None])
