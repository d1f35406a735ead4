"""Free growth from an initial stem curved at its tip, against an independent integrator.

The cells grown after t0 start along the initial curve's tip tangent (ic4), (Pex).  The
reference here integrates the continuous flow (E5) with Psi of (PSD) (a tree stem,
alpha = inf) written for the unit tangent k(t, sigma) of each cell sigma in [0, T]:

    k_t(t, sigma) = I(t, sigma ^ t) x k(t, sigma),
    I(t, s) = int_0^s kappa e^{-beta (t - sigma')} (k(t, sigma') x e3) d sigma',

from k(t0, sigma) = the initial curve's tangent at arc length sigma ^ t0: the cells not
yet born keep the tip's tangent, as (Pex) says.  A planar stem is the same flow in the
vertical plane (x, z) of space.  I is a trapezoid sum on a fine grid with t0 among its
nodes; between two grid nodes the right-hand side is smooth in t, so scipy's ``solve_ivp``
integrates from node to node; two grids combined by Richardson give the reference.
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import cumulative_trapezoid, solve_ivp

from stemsolver import CurveStem, Model, Scene, SolverOptions, simulate
from stemsolver.problem.paper import parabola

E3 = np.array([0.0, 0.0, 1.0])
T, BETA, KAPPA = 4.0, 0.5, 1.0
RESOLUTIONS = (0.02, 0.01, 0.005)
CELLS = 800  # the reference's coarse grid on [0, T]: h = 0.005, and a grid of h / 2


def flow(tangent, t0: float, cells: int) -> tuple[np.ndarray, np.ndarray]:
    """Grid sigma (the nodes j T / cells and t0) and P(T, sigma) of the flow above, from the
    initial tangent ``tangent(s)`` (s in [0, t0], (M,) -> (M, 3))."""
    sigma = np.union1d(np.linspace(0.0, T, cells + 1), [t0])
    width = np.diff(sigma)
    k0 = tangent(np.minimum(sigma, t0))

    def rate(t, y, m):
        """dk/dt with the nodes 0..m born (sigma_m <= t < sigma_{m+1})."""
        k = y.reshape(-1, 3)
        psi = KAPPA * np.exp(-BETA * (t - sigma[:m + 1]))[:, None] * np.cross(k[:m + 1], E3)
        inner = np.zeros_like(k)
        inner[1:m + 1] = np.cumsum(width[:m, None] * (psi[1:] + psi[:-1]) / 2, axis=0)
        if m + 1 < len(sigma):  # the partial cell [sigma_m, t] ends at the tip, where k is the unborn cells'
            inner[m + 1:] = inner[m] + (t - sigma[m]) * (psi[m] + KAPPA * np.cross(k[m + 1], E3)) / 2
        return np.cross(inner, k).ravel()

    y = k0.ravel()
    first = int(np.searchsorted(sigma, t0))
    for m in range(first, len(sigma) - 1):
        y = solve_ivp(rate, (sigma[m], sigma[m + 1]), y, method="RK45", rtol=1e-11, atol=1e-13,
                      first_step=width[m], args=(m,)).y[:, -1]
    return sigma, cumulative_trapezoid(y.reshape(-1, 3), sigma, axis=0, initial=0.0)


def at(grid: tuple[np.ndarray, np.ndarray], s: np.ndarray) -> np.ndarray:
    """P of a grid (sigma, P) at its nodes s."""
    sigma, P = grid
    index = np.searchsorted(sigma, s - 1e-9)
    np.testing.assert_allclose(sigma[index], s, rtol=0, atol=1e-12)
    return P[index]


def reference(tangent, t0: float, s: np.ndarray) -> np.ndarray:
    """P(T, s) at the arc lengths s (nodes of both grids): (4 P_{h/2} - P_h) / 3."""
    coarse, fine = (at(flow(tangent, t0, cells), s) for cells in (CELLS, 2 * CELLS))
    return (4 * fine - coarse) / 3


def parabola_case():
    """Simulation 1's parabola x = 1 - (y - 1)^2, 0 <= y <= 1, in the plane (x, z)."""
    def arc(y):
        w = 2 * (1 - y)
        return (2 * np.sqrt(5) + np.arcsinh(2) - w * np.sqrt(1 + w * w) - np.arcsinh(w)) / 4

    y = np.linspace(0.0, 1.0, 200001)
    s = arc(y)

    def tangent(sigma):
        w = 2 * (1 - np.interp(sigma, s, y))
        return np.stack((w, np.zeros_like(w), np.ones_like(w)), axis=1) / np.sqrt(1 + w * w)[:, None]

    return CurveStem(parabola, 0.0, 1.0), tangent, float(s[-1]), [0, 2]


RADIUS, RISE = 0.15, 0.1  # the helix's radius and rise per radian
SPEED = np.hypot(RADIUS, RISE)  # arc length per radian


def helix_case():
    """A helix about the vertical of radius 0.15 and rise 0.1, from the root, 1.12 long."""
    def helix(u):
        return np.stack((RADIUS * (1 - np.cos(u)), RADIUS * np.sin(u), RISE * u), axis=1)

    def tangent(sigma):
        u = sigma / SPEED
        return np.stack((RADIUS * np.sin(u), RADIUS * np.cos(u), np.full_like(u, RISE)), axis=1) / SPEED

    return CurveStem(helix, 0.0, 1.12 / SPEED), tangent, 1.12, [0, 1, 2]


@pytest.mark.slow
@pytest.mark.parametrize("case", [parabola_case, helix_case], ids=["2d-simulation1-parabola", "3d-helix"])
def test_free_growth_from_a_curved_stem_is_second_order_with_midpoint(case):
    """The node error max_i |P_i - P(T, i ds)| falls by 4 per halving of ds = dt: order 2.

    With the new cells along the last segment's tangent instead of the tip's, it is order 1
    (the direction of everything grown after t0 is off by half a segment's turn)."""
    stem, tangent, t0, axes = case()
    assert stem.arc_length() == pytest.approx(t0, abs=1e-8)  # the chord sum of FINE_SAMPLES points
    s = np.arange(round(T / RESOLUTIONS[-1]) + 1) * RESOLUTIONS[-1]
    exact = reference(tangent, t0, s)[:, axes]
    errors = []
    for ds in RESOLUTIONS:
        run = simulate(Scene(stem), Model(beta=BETA, kappa=KAPPA), SolverOptions(ds=ds, T=T, scheme="midpoint"))
        P = run.records[-1].P
        every = round(ds / RESOLUTIONS[-1])
        errors.append(np.linalg.norm(P - exact[::every], axis=1).max())
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(np.abs(orders - 2) < 0.1), (errors, orders)
    assert errors[-1] < 1e-5


def test_the_reference_converges_on_its_own_grids():
    """The flow on grids h, h/2, h/4: the Richardson values of (h, h/2) and (h/2, h/4) agree far
    below the solver's errors (1e-5 at ds = 0.005), so they measure the solver, not the reference."""
    _, tangent, t0, _ = parabola_case()
    s = np.arange(201) * 0.02
    P = [at(flow(tangent, t0, cells), s) for cells in (CELLS // 4, CELLS // 2, CELLS)]
    first, second = (4 * P[1] - P[0]) / 3, (4 * P[2] - P[1]) / 3
    assert np.abs(P[2] - P[1]).max() > 1e-6  # the trapezoid sums alone are not converged
    assert np.abs(second - first).max() < 1e-7
