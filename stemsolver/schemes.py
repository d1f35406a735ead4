"""Time-stepping schemes for the regular operator (41) and the rotation (pig).

Each scheme says how the cumulative integral int_0^s Psi d sigma is taken on
the segments and how a rotation field is applied to the tangents:

- ``rotation`` (default): Lie splitting with exact rotations, k <- R[dt I(s)] k,
  I by the midpoint rule at each segment's middle.  |k| = 1 and every segment
  length are kept exactly.
- ``euler``: the paper's own scheme (Section 7): forward Euler, k <- k + dt I x k,
  with trapezoid sums.  |k| drifts by O(dt^2) per step; kept as the baseline.
"""
from __future__ import annotations

import numpy as np
from scipy.integrate import cumulative_trapezoid

from .geometry import rotate, spin


class Scheme:
    """A way of integrating Psi along the stem and of applying rotations."""

    name = "scheme"

    def cumulative(self, weighted: np.ndarray, stem) -> tuple[np.ndarray, np.ndarray]:
        """(I at each segment, I over the whole grown part) from Psi_l h_l."""
        raise NotImplementedError

    def apply(self, k: np.ndarray, w: np.ndarray) -> np.ndarray:
        """Apply the rotation vectors w to the tangents k."""
        raise NotImplementedError


class LieRotation(Scheme):
    name = "rotation"

    def cumulative(self, weighted, stem):
        c = np.cumsum(weighted, axis=0)
        return c - weighted / 2, c[-1]

    def apply(self, k, w):
        return rotate(k, w)


class ForwardEuler(Scheme):
    name = "euler"

    def cumulative(self, weighted, stem):
        h = stem.h if weighted.ndim == 1 else stem.h[:, None]
        psi, sigma = weighted / h, stem.sigma
        inner = cumulative_trapezoid(psi, x=sigma, axis=0, initial=0) + psi[0] * sigma[0]
        return inner, inner[-1] + psi[-1] * (stem.t - sigma[-1])

    def apply(self, k, w):
        return k + spin(w, k)


SCHEME_CLASSES = {cls.name: cls for cls in (LieRotation, ForwardEuler)}


def make_scheme(name: str) -> Scheme:
    return SCHEME_CLASSES[name]()
