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

A scheme's ``turn`` is one evaluation of Psi and the update it drives; for the
exponential schemes it is one compiled kernel, :func:`rotation_step` (Psi, the
midpoint rule and the rotations), called through ``GrowthField.evaluate``, which
makes clinging's distance query first and keeps the work's counters.
"""
from __future__ import annotations

import copy

import numpy as np

from .forces import psi_weighted
from ..geometry.vectors import midpoint_sums, spin, turn
from ..compiled.jit import kernel
from ..problem.model import SCHEMES

#: An empty rotation field of each dimension, (0,) in the plane and (0, 3) in space: its shape picks
#: the planar or the spatial rotation when a step's kernel is compiled.
NO_ROTATION = {2: np.zeros(0), 3: np.zeros((0, 3))}


@kernel
def rotation_step(k, k_ext, dt, like, k_psi, lengths, decay, kappa, phi, normal, gamma, delta0):
    """The exponential Euler step of (41): k <- R[dt I] k on the segments and k_ext <- R[dt I_tip]
    k_ext, I(s) = int_0^s Psi by the midpoint rule at each segment's middle, Psi = ``psi_weighted``
    of the state (k_psi, lengths, decay, phi, normal), which may have more segments than k (its
    first len(k) rows of I are used); ``like`` is a ``NO_ROTATION``.  Returns k, k_ext and the
    number of points where grad psi was evaluated."""
    weighted, evaluated = psi_weighted(k_psi, lengths, decay, kappa, phi, normal, gamma, delta0)
    inner, total = midpoint_sums(weighted, np.ones(len(weighted)))
    if like.ndim == 1:
        k, k_ext = turn(k, k_ext, inner[:, 0], total[0], dt)
    else:
        k, k_ext = turn(k, k_ext, inner, total, dt)
    return k, k_ext, evaluated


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

    def turn(self, stem, state, growth, dt: float) -> None:
        """k <- the step of (41) over dt of the tangents of ``stem`` and of its extension k_ext, with
        Psi frozen at ``state`` (``stem`` itself, or a state of the same stem later in the step)."""
        raise NotImplementedError

    def advance(self, stem, growth, t: float) -> None:
        """One regular step from stem.t to t with Psi frozen at stem.t, then growth to t."""
        if growth.active:
            self.turn(stem, stem, growth, t - stem.t)
        stem.grow(t)


class LieRotation(Scheme):
    name = "rotation"

    def turn(self, stem, state, growth, dt):
        stem.k, stem.k_ext = growth.evaluate(state, rotation_step, stem.k, stem.k_ext, float(dt),
                                             NO_ROTATION[stem.dim])


class ForwardEuler(Scheme):
    name = "euler"

    def cumulative(self, weighted: np.ndarray, stem) -> tuple[np.ndarray, np.ndarray]:
        """(I at each segment, I over the whole grown part) from Psi_l h_l, by trapezoids."""
        from scipy.integrate import cumulative_trapezoid  # only for this scheme: scipy.integrate is slow to import

        h = stem.h if weighted.ndim == 1 else stem.h[:, None]
        psi, sigma = weighted / h, stem.sigma
        inner = cumulative_trapezoid(psi, x=sigma, axis=0, initial=0) + psi[0] * sigma[0]
        return inner, inner[-1] + psi[-1] * (stem.t - sigma[-1])

    def apply(self, k: np.ndarray, w: np.ndarray) -> np.ndarray:
        """k + w x k: the rotation vectors w applied to the tangents k to first order."""
        return k + spin(w, k)

    def turn(self, stem, state, growth, dt):
        inner, total = self.cumulative(growth.weighted(state), state)
        stem.k = self.apply(stem.k, dt * inner[:stem.n])
        stem.k_ext = self.apply(stem.k_ext[None], dt * total[None])[0]


class ExponentialMidpoint(LieRotation):
    name = "midpoint"
    order = 2

    def advance(self, stem, growth, t):
        """k(t) = R[dt I(t_{k-1/2}, s; half-step state)] k(t_{k-1}), then growth to t."""
        if growth.active:
            half = copy.copy(stem)  # Stem updates reassign its arrays, never write into them
            super().advance(half, growth, (stem.t + t) / 2)
            self.turn(stem, half, growth, t - stem.t)
        stem.grow(t)


class Strang(ExponentialMidpoint):
    name = "strang"

    def advance(self, stem, growth, t):
        """The closing half step R(dt/2) of the previous step and the opening one of this."""
        super().advance(stem, growth, (stem.t + t) / 2)
        super().advance(stem, growth, t)


SCHEME_CLASSES = {cls.name: cls for cls in (LieRotation, ForwardEuler, ExponentialMidpoint, Strang)}
if tuple(SCHEME_CLASSES) != SCHEMES:  # the options validate a scheme by its name in SCHEMES
    raise ImportError(f"the schemes {tuple(SCHEME_CLASSES)} differ from stemsolver.problem.model.SCHEMES {SCHEMES}")


def make_scheme(name: str) -> Scheme:
    return SCHEME_CLASSES[name]()
