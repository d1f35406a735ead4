"""The integral I(t, s) = int_0^{s ^ t} Psi d sigma of (41) as each scheme computes it, and the
Euler update as the first-order expansion of the exact rotation (R).

``euler`` sums trapezoids between the segment midpoints (and rectangles for the two
end pieces [0, sigma_0] and [sigma_n, t]), ``rotation`` takes the midpoint rule
(``midpoint_sums`` of Psi_l h_l, inside its compiled step ``rotation_step``): both are
second order in ds, here against a Psi whose integral is known in closed form.
"""
from __future__ import annotations

import numpy as np
import pytest

from stemsolver.geometry.vectors import columns, midpoint_sums, rotate
from stemsolver.problem.initial import segment_params
from stemsolver.regular.schemes import ForwardEuler
from stemsolver.problem.stem import Stem


class MidpointRule:
    """The integral of ``rotation`` (and ``midpoint``, ``strang``): its step sums Psi_l h_l by
    ``midpoint_sums`` with unit lengths."""

    name = "rotation"

    @staticmethod
    def cumulative(weighted: np.ndarray, stem: Stem) -> tuple[np.ndarray, np.ndarray]:
        inner, total = midpoint_sums(columns(weighted), np.ones(len(weighted)))
        return (inner[:, 0], total[0]) if weighted.ndim == 1 else (inner, total)


def psi(sigma: np.ndarray, dim: int) -> np.ndarray:
    """A smooth Psi of sigma: a scalar in 2D, a vector in 3D."""
    if dim == 2:
        return np.cos(3 * sigma) + 0.5
    return np.stack((np.cos(3 * sigma) + 0.5, np.sin(2 * sigma), 1.0 + sigma), axis=-1)


def integral(s: np.ndarray, dim: int) -> np.ndarray:
    """int_0^s Psi, in closed form."""
    if dim == 2:
        return np.sin(3 * s) / 3 + 0.5 * s
    return np.stack((np.sin(3 * s) / 3 + 0.5 * s, (1 - np.cos(2 * s)) / 2, s + s ** 2 / 2), axis=-1)


def errors(scheme, ds: float, dim: int) -> tuple[float, float]:
    T = 1.2 + 0.4 * ds  # the tip segment is 0.4 ds long at every ds
    h = segment_params(T, ds)
    stem = Stem(np.tile(np.eye(dim)[-1], (len(h), 1)), h, ds)
    weighted = psi(stem.sigma, dim) * (h if dim == 2 else h[:, None])  # Psi_l h_l, as GrowthField returns it
    inner, total = scheme.cumulative(weighted, stem)
    return (float(np.abs(inner - integral(stem.sigma, dim)).max()),
            float(np.abs(total - integral(np.array(T), dim)).max()))


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("scheme", [ForwardEuler(), MidpointRule()], ids=lambda s: s.name)
def test_the_integral_of_psi_is_second_order_in_ds(scheme, dim):
    coarse, fine = errors(scheme, 0.02, dim), errors(scheme, 0.01, dim)
    for e_coarse, e_fine in zip(coarse, fine):
        assert e_coarse < 5 * 0.02 ** 2
        assert e_fine < 5 * 0.01 ** 2
        assert e_coarse / e_fine > 3.0, (coarse, fine)


@pytest.mark.parametrize("dim", [2, 3])
def test_the_euler_update_is_the_exact_rotation_to_first_order(dim):
    rng = np.random.default_rng(4)
    k = rng.normal(size=(50, dim))
    k /= np.linalg.norm(k, axis=1, keepdims=True)
    direction = rng.normal(size=50) if dim == 2 else rng.normal(size=(50, 3))
    for scale in (1e-2, 1e-3):
        w = scale * direction
        gap = np.abs(ForwardEuler().apply(k, w) - rotate(k, w)).max()
        assert gap < 2 * scale ** 2 * np.abs(direction).max() ** 2
        assert np.abs(ForwardEuler().apply(k, w) - k).max() > 0.1 * scale


@pytest.mark.parametrize("dim", [2, 3])
def test_for_a_linear_psi_the_errors_are_those_of_the_end_pieces(dim):
    """Psi = a + b sigma: trapezoids and the midpoint rule are exact on it, so what is left is the
    rectangle rule on [0, sigma_0] and [sigma_n, t] with Psi(sigma_0), Psi(sigma_n) (euler: +b sigma_0^2 / 2
    and -b (t - sigma_n)^2 / 2)
    and, for ``rotation``'s I at a midpoint, the half segment below it (+b h_i^2 / 8)."""
    a, b = (0.7, 1.9) if dim == 2 else (np.array([0.7, -0.2, 1.0]), np.array([1.9, 0.5, -1.1]))
    ds, T = 0.05, 1.03
    h = segment_params(T, ds)
    stem = Stem(np.tile(np.eye(dim)[-1], (len(h), 1)), h, ds)
    sigma = stem.sigma if dim == 2 else stem.sigma[:, None]
    weighted = (a + b * sigma) * (h if dim == 2 else h[:, None])
    exact = a * sigma + b * sigma ** 2 / 2
    exact_total = a * T + b * T ** 2 / 2
    inner, total = ForwardEuler().cumulative(weighted, stem)
    np.testing.assert_allclose(inner, exact + b * stem.sigma[0] ** 2 / 2, atol=1e-13)
    np.testing.assert_allclose(total, exact_total + b * stem.sigma[0] ** 2 / 2 - b * (T - stem.sigma[-1]) ** 2 / 2,
                               atol=1e-13)
    inner, total = MidpointRule().cumulative(weighted, stem)
    hh = h if dim == 2 else h[:, None]
    np.testing.assert_allclose(inner, exact + b * hh ** 2 / 8, atol=1e-13)
    np.testing.assert_allclose(total, exact_total, atol=1e-13)
