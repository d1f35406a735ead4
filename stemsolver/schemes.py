"""Time-stepping schemes for the regular operator (41).

A scheme advances the stem from t_{k-1} to t_k without the obstacles: it
integrates k_t(s) = (int_0^{s ^ t} Psi d sigma) x k(s) (41), (E6) over one step
and grows the tip (Pex); the push-out (pig) then follows in the solver, with the
exact rotation whatever the scheme.

- ``euler``: the paper's own scheme (Section 7): forward Euler of (2d)/(E2) for
  the tangent, k <- k + dt I x k, I by trapezoid sums, as the paper's Matlab code
  does it; the push-out is the exact rotation (pig), as for every scheme.  |k|^2
  grows by (dt |I|)^2 per step (Simulation 2, gamma = 7: max | |k| - 1 | = 0.36,
  0.28, 0.12 at ds = 0.02, 0.01, 0.005, and the stem is as much too long); order 1.
- ``rotation``: Lie splitting with exact rotations (exponential Euler),
  k <- R[dt I(t_{k-1}, s)] k, I by the midpoint rule at each segment's middle
  (second order in ds).  |k| = 1 and every segment length are kept exactly;
  order 1 in dt.
- ``midpoint``: the exponential midpoint rule, a second-order Lie-group
  (Runge-Kutta-Munthe-Kaas) step: a ``rotation`` half step and growth to
  t_{k-1/2} give the half-step state, whose I rotates the tangents of t_{k-1} by
  the full step.  Exact rotations, order 2 in dt, two evaluations of Psi.
- ``strang``: Strang splitting R(dt/2) o P o R(dt/2) around the push-out P, R the
  ``midpoint`` flow.  The push-out at t_k acts on the grown part [0, t_k] and
  must be the last operator before a state is reported, so the records are the
  states right after P: the half step R(dt/2) that closes step k and the one that
  opens step k+1 are applied back to back, as two ``midpoint`` half steps with
  growth to t_{k-1/2} and t_k in between.  The push-out is a projection (it has no
  time step of its own and P o P = P), so around it Strang is Lie splitting with
  a finer regular flow: its order against the push-out is that of Lie.
"""
from __future__ import annotations

import copy

import numpy as np

from .geometry import columns, midpoint_sums, spin, turn


class Scheme:
    """A regular step (41) with growth (Pex).

    Attributes
    ----------
    name : str
        The value of ``SolverOptions.scheme`` that selects it.
    order : int
        Design order in dt of the regular step.
    """

    name = "scheme"
    order = 1

    def cumulative(self, weighted: np.ndarray, stem) -> tuple[np.ndarray, np.ndarray]:
        """(I at each segment, I over the whole grown part) from Psi_l h_l."""
        raise NotImplementedError

    def apply(self, k: np.ndarray, w: np.ndarray) -> np.ndarray:
        """Apply the rotation vectors w to the tangents k."""
        raise NotImplementedError

    def rates(self, stem, growth) -> tuple[np.ndarray, np.ndarray]:
        """I(t, s) = int_0^{s ^ t} Psi d sigma on the segments and at the tip, (41)."""
        return self.cumulative(growth.weighted(stem, stem.nodes()), stem)

    def rotate(self, stem, rates: tuple[np.ndarray, np.ndarray], dt: float) -> None:
        """k <- R[dt I] k on the segments and the extension k_ext (41)."""
        inner, total = rates
        stem.k = self.apply(stem.k, dt * inner[:stem.n])
        stem.k_ext = self.apply(stem.k_ext[None], dt * total[None])[0]

    def advance(self, stem, growth, t: float) -> None:
        """One regular step from stem.t to t with Psi frozen at stem.t, then growth to t."""
        if growth.active:
            self.rotate(stem, self.rates(stem, growth), t - stem.t)
        stem.grow(t)


class LieRotation(Scheme):
    name = "rotation"

    def cumulative(self, weighted, stem):
        inner, total = midpoint_sums(columns(weighted), np.ones(len(weighted)))
        return (inner[:, 0], total[0]) if weighted.ndim == 1 else (inner, total)

    def rotate(self, stem, rates, dt):
        stem.k, stem.k_ext = turn(stem.k, stem.k_ext, *rates, dt)


class ForwardEuler(Scheme):
    name = "euler"

    def cumulative(self, weighted, stem):
        from scipy.integrate import cumulative_trapezoid  # only for this scheme: scipy.integrate is slow to import

        h = stem.h if weighted.ndim == 1 else stem.h[:, None]
        psi, sigma = weighted / h, stem.sigma
        inner = cumulative_trapezoid(psi, x=sigma, axis=0, initial=0) + psi[0] * sigma[0]
        return inner, inner[-1] + psi[-1] * (stem.t - sigma[-1])

    def apply(self, k, w):
        return k + spin(w, k)


class ExponentialMidpoint(LieRotation):
    name = "midpoint"
    order = 2

    def advance(self, stem, growth, t):
        """k(t) = R[dt I(t_{k-1/2}, s; half-step state)] k(t_{k-1}), then growth to t."""
        if growth.active:
            half = copy.copy(stem)  # Stem updates reassign its arrays, never write into them
            super().advance(half, growth, (stem.t + t) / 2)
            self.rotate(stem, self.rates(half, growth), t - stem.t)
        stem.grow(t)


class Strang(ExponentialMidpoint):
    name = "strang"

    def advance(self, stem, growth, t):
        """The closing half step R(dt/2) of the previous step and the opening one of this."""
        super().advance(stem, growth, (stem.t + t) / 2)
        super().advance(stem, growth, t)


SCHEME_CLASSES = {cls.name: cls for cls in (LieRotation, ForwardEuler, ExponentialMidpoint, Strang)}


def make_scheme(name: str) -> Scheme:
    return SCHEME_CLASSES[name]()
