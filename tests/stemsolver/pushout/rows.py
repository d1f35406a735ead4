"""The rows C, D of the push-out's linearisation at given tangents and cumulative rotation, for the tests.

The push-out makes its rows in its rounds (:func:`stemsolver.pushout.sqp.rows`: in the plane the
iterate's nodes and middles, in space from an iterate's tangents and the cosine and sine of |Omega|
that the rotation (pig) took); the tests take them at tangents and an Omega of their own (an iterate
of the exact rotation of ``tests/stemsolver/pushout/pushout_oracle.py``, random ones): in the plane
the nodes and middles of the tangents, in space from the same per-segment update of
:mod:`stemsolver.pushout.dual` (``segment_rows_space``), so that the kernels that read the rows and
that update are checked against dense definitions on their own.
"""
from __future__ import annotations

import math

import numpy as np

from stemsolver.compiled.jit import kernel
from stemsolver.geometry.vectors import cos_sin_near, node_sums, segment_middles
from stemsolver.pushout.dual import segment_rows_space


def rows_plane(k: np.ndarray, ell: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """C (n+1, 1, 2) and D (n, 1, 2) in the plane: the nodes P_j and the middles M_l of the stem
    with tangents k from the origin (the kernels apply them by the cross product with n)."""
    n = k.shape[0]
    return node_sums(k, ell).reshape(n + 1, 1, 2), segment_middles(k, ell).reshape(n, 1, 2)


@kernel
def rows_space(k, ell, Omega):
    """C (n+1, 3, 3) and D (n, 3, 3) in space: F_l = ell_l J(Omega_l)^T [k_l]_x, J the left
    Jacobian of SO(3) (``segment_rows_space``), with the cosine and sine of |Omega_l| as the rotation
    (pig) takes them from the angle 0."""
    n = k.shape[0]
    C = np.zeros((n + 1, 3, 3))
    D = np.empty((n, 3, 3))
    run = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    for l in range(n):
        theta = math.sqrt(Omega[l, 0] ** 2 + Omega[l, 1] ** 2 + Omega[l, 2] ** 2)
        c, s = cos_sin_near(theta, 0.0, 1.0, 0.0)
        run = segment_rows_space(C, D, l, run, k, ell, Omega[l, 0], Omega[l, 1], Omega[l, 2], c, s)
    return C, D


def linearise(k: np.ndarray, ell: np.ndarray, Omega: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The rows C, D at the iterate with tangents k and cumulative rotation Omega: planar for Omega of
    shape (n,), spatial (the left Jacobian) for (n, 3)."""
    if Omega.ndim == 1:
        return rows_plane(k, ell)
    return rows_space(k, ell, Omega)
