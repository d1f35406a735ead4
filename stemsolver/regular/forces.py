"""The regular part Psi of the growth law, (PSD) and (PSD2), on each segment.

Psi(t, sigma) = (1 - e^{-alpha (t - sigma)}) e^{-beta (t - sigma)}
                ( kappa (k x e3) + grad psi(P) x k ),

evaluated at the segment midpoints.  The elongation factor is already in the
physical lengths ell of :class:`stemsolver.problem.stem.Stem`, so Psi h = Psi_0 ell with
Psi_0 the bracket times the stiffness factor.  Gravity is evaluated only when
kappa != 0, clinging only for vines and only at points within delta0 of an
obstacle (grad psi vanishes elsewhere).  The run's :class:`~stemsolver.work.Work`
counts the points where grad psi was computed (``psi_evaluations``) and holds,
in ``effect_seconds``, the wall time of clinging's distance queries
(``clinging``) and of the compiled step that sums the bracket and applies it
(``gravity`` when gravity is on, else ``clinging``): a scheme's step calls
:func:`psi_weighted` inside its own kernel after the query, both timed there
(:func:`stemsolver.regular.schemes.regular_advance`, whose arguments
``GrowthField.forces`` gives and whose work ``GrowthField.count`` counts);
``GrowthField.weighted`` evaluates Psi at a state from Python.
"""
from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING

import numpy as np

from ..shapes.field import DistanceField, MiddleBounds
from ..compiled.jit import kernel
from ..problem.stem import Stem
from ..work import Work

if TYPE_CHECKING:  # the model imports the schemes, which import this module
    from ..problem.model import Model


@kernel
def psi_weighted(k, lengths, decay, kappa, phi, normal, gamma, delta0):
    """Psi_l ell_l per segment, (n, r), and the number of points where grad psi was evaluated;
    ``decay`` = e^{-beta (t - sigma)} at the segment middles (:meth:`~stemsolver.problem.stem.Stem.decay`).

    Gravity kappa (k x e3); clinging grad psi x k with grad psi = eta'(d) n,
    eta'(d) = gamma e^{-d} below delta0 (Section 7), at the points where
    ``phi`` < delta0 (``phi`` is empty for a stem without clinging).
    """
    n, d = k.shape
    out = np.empty((n, 1 if d == 2 else 3))
    evaluated = 0
    clinging = phi.size > 0
    for i in range(n):  # each segment's bracket in numbers (registers), written once
        if d == 2:
            b0, b1, b2 = kappa * k[i, 0], 0.0, 0.0  # k x e2 in the plane
        else:
            b0, b1, b2 = kappa * k[i, 1], kappa * -k[i, 0], 0.0
        if clinging and phi[i] < delta0:
            evaluated += 1
            g = gamma * math.exp(-max(phi[i], 0.0))
            if d == 2:
                b0 += g * normal[i, 0] * k[i, 1] - g * normal[i, 1] * k[i, 0]
            else:
                g0, g1, g2 = g * normal[i, 0], g * normal[i, 1], g * normal[i, 2]
                b0 += g1 * k[i, 2] - g2 * k[i, 1]
                b1 += g2 * k[i, 0] - g0 * k[i, 2]
                b2 += g0 * k[i, 1] - g1 * k[i, 0]
        weight = decay[i] * lengths[i]
        out[i, 0] = b0 * weight
        if d == 3:
            out[i, 1], out[i, 2] = b1 * weight, b2 * weight
    return out, evaluated


class GrowthField:
    """Psi of (PSD2) integrated against d sigma: Psi_l * h_l per segment, for the compiled steps of
    the schemes (:mod:`stemsolver.regular.schemes`)."""

    def __init__(self, model: Model, effects: frozenset[str], field: DistanceField, dim: int,
                 work: Work | None = None):
        self.model = model
        self.gravity = "gravity" in effects
        self.clinging = model.clinging if "clinging" in effects else None
        self.field = field
        self.work = Work(effects, len(field.obstacles)) if work is None else work
        self._none = np.zeros(0), np.zeros((0, dim))
        self.middle_bounds = MiddleBounds(dim, len(field.obstacles))  # what clinging's last query left
        self._beta, self._kappa = float(model.beta), float(model.kappa if self.gravity else 0.0)
        gamma, delta0 = (self.clinging.gamma, self.clinging.delta0) if self.clinging is not None else (0.0, 0.0)
        self._forces = self._kappa, float(gamma), float(delta0), self.clinging is not None, self.active

    @property
    def active(self) -> bool:
        return self.gravity or self.clinging is not None

    @property
    def beta(self) -> float:
        return self._beta

    def forces(self) -> tuple[float, float, float, bool, bool]:
        """(kappa, gamma, delta0, clinging, active) of a compiled regular step: kappa 0 without gravity,
        gamma and delta0 0 without clinging."""
        return self._forces

    def count(self, evaluated: int, seconds_query: float, seconds_step: float) -> None:
        """Count a compiled step's work: the points where grad psi was evaluated, the seconds of clinging's
        distance queries (to ``clinging``) and of the step that sums the bracket and applies it (to
        ``gravity`` when gravity is on, else ``clinging``)."""
        self.work.psi_evaluations += evaluated
        if self.clinging is not None:
            self.work.effect_seconds["clinging"] += seconds_query
        self.work.effect_seconds["gravity" if self.gravity else "clinging"] += seconds_step

    def evaluate(self, stem: Stem, step, *args) -> list:
        """``step(*args, *psi)``: a compiled step that evaluates Psi once, at the state ``stem``,
        with ``psi`` the arguments of :func:`psi_weighted` there (clinging's distance query at the
        segment middles is made here).  Returns the outputs of ``step`` but its last, the number
        of points where grad psi was evaluated, which goes to the work (:meth:`count`), as do the
        seconds of the query and of the step."""
        phi, normal = self._none
        kappa, gamma, delta0, clinging, _ = self.forces()
        clock = queried = time.perf_counter()
        if clinging:
            phi, normal = self.field.at_middles(stem.k, stem.lengths, delta0, self.middle_bounds)
            if self.gravity:  # the query is clinging's, the step gravity's; without gravity both are clinging's
                queried = time.perf_counter()
        *out, evaluated = step(*args, stem.k, stem.lengths, stem.decay(self._beta), kappa, phi, normal, gamma, delta0)
        self.count(evaluated, queried - clock, time.perf_counter() - queried)
        return out

    def weighted(self, stem: Stem) -> np.ndarray:
        """Psi_l ell_l-weighted per segment, shape (n,) in 2D and (n, 3) in 3D."""
        out, = self.evaluate(stem, psi_weighted)
        return out[:, 0] if stem.dim == 2 else out
