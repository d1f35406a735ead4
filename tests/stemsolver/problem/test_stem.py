"""The discrete stem (``stemsolver.problem.stem``) against its definitions, computed independently.

Segment i is born over [s_i, s_i + h_i], s_i = i ds; its physical length is (PP)
ell_i = int_{s_i}^{s_i + h_i} (1 - e^{-alpha (t - sigma)}) d sigma (here by
quadrature), = h_i when alpha = inf; the nodes are P_0 = 0, P_{i+1} = P_i + ell_i k_i;
beyond the tip the stem grows straight along k_ext (Pex).
"""
from __future__ import annotations

import copy
import math

import numpy as np
import pytest
from scipy.integrate import quad

from stemsolver.problem.initial import segment_params
from stemsolver.problem.stem import Stem

DS = 0.1


def tangents(n: int, dim: int, seed: int = 1) -> np.ndarray:
    k = np.random.default_rng(seed).normal(size=(n, dim))
    return k / np.linalg.norm(k, axis=1, keepdims=True)


def stem(t: float = 0.75, dim: int = 2, alpha: float = math.inf) -> Stem:
    h = segment_params(t, DS)
    return Stem(tangents(len(h), dim), h, DS, alpha)


@pytest.mark.parametrize("dim", [2, 3])
def test_the_grid_of_a_stem(dim):
    s = stem(0.75, dim)
    h = np.array([DS] * 7 + [0.75 - 7 * DS])
    assert s.n == 8 and s.dim == dim and s.t == pytest.approx(0.75, abs=1e-15) and isinstance(s.t, float)
    np.testing.assert_allclose(s.h, h, atol=1e-15)
    np.testing.assert_allclose(s.start, DS * np.arange(8), atol=1e-15)
    np.testing.assert_allclose(s.sigma, DS * np.arange(8) + h / 2, atol=1e-15)
    np.testing.assert_allclose(s.age, 0.75 - (DS * np.arange(8) + h / 2), atol=1e-15)
    np.testing.assert_array_equal(Stem(s.k, s.h, DS, k_ext=s.k[0]).k_ext, s.k[0])  # a given extension is kept


@pytest.mark.parametrize("alpha", [0.7, 4.0, 50.0])
def test_segment_lengths_are_the_integral_pp(alpha):
    s = stem(0.75, alpha=alpha)
    ell = [quad(lambda sigma: 1.0 - math.exp(-alpha * (s.t - sigma)), a, a + h, epsabs=1e-15, epsrel=1e-13)[0]
           for a, h in zip(s.start, s.h)]
    np.testing.assert_allclose(s.lengths, ell, rtol=1e-12, atol=1e-15)
    assert s.lengths.sum() == pytest.approx(s.t - (1 - math.exp(-alpha * s.t)) / alpha, rel=1e-12)
    assert np.all(np.diff(s.lengths[:-1]) < 0), "older segments have grown longer"


def test_without_elongation_the_lengths_are_the_parameter_lengths():
    s = stem(0.75)
    np.testing.assert_array_equal(s.lengths, s.h)


@pytest.mark.parametrize("alpha", [math.inf, 2.0])
@pytest.mark.parametrize("dim", [2, 3])
def test_nodes_and_midpoints_add_up_the_segments(alpha, dim):
    s = stem(0.75, dim, alpha)
    nodes = s.nodes()
    assert nodes.shape == (s.n + 1, dim)
    expected = [np.zeros(dim)]
    for ell, k in zip(s.lengths, s.k):
        expected.append(expected[-1] + ell * k)
    np.testing.assert_allclose(nodes, expected, atol=1e-14)
    mid = s.midpoints()
    np.testing.assert_allclose(mid, [0.5 * (a + b) for a, b in zip(expected[:-1], expected[1:])], atol=1e-14)


def test_with_tangents_is_a_new_stem_and_leaves_the_original_alone():
    s = stem(0.75)
    k0, ext0 = s.k.copy(), s.k_ext.copy()
    other = s.with_tangents(-s.k)
    assert other is not s
    np.testing.assert_array_equal(other.k, -k0)
    np.testing.assert_array_equal(s.k, k0)
    np.testing.assert_array_equal(other.k_ext, ext0)
    np.testing.assert_allclose(other.nodes(), -s.nodes(), atol=1e-15)


@pytest.mark.parametrize("dim", [2, 3])
def test_growth_continues_along_the_extension_and_keeps_the_old_tangents(dim):
    s = stem(0.75, dim)
    old = s.k.copy()
    s.k_ext = tangents(1, dim, seed=7)[0]
    s.grow(1.02)
    assert s.t == 1.02 and s.n == 11
    np.testing.assert_allclose(s.h, segment_params(1.02, DS), atol=1e-15)
    np.testing.assert_array_equal(s.k[:8], old)
    np.testing.assert_array_equal(s.k[8:], np.tile(s.k_ext, (3, 1)))
    tip = s.nodes()[-1]
    s.grow(1.03)  # within the tip segment: no new segment, the tip segment is longer
    assert s.n == 11 and s.h[-1] == pytest.approx(0.03, abs=1e-12)
    np.testing.assert_allclose(s.nodes()[-1], tip + 0.01 * s.k[-1], atol=1e-14)


def test_the_grid_is_computed_once_per_state_and_again_after_t_or_h_is_reassigned():
    """age and lengths are kept until t or h is reassigned (either alone), then follow them: against
    t - sigma and the (PP) integral by quadrature at the new state."""
    s = stem(0.75, alpha=2.0)

    def expected(t, h):
        start = DS * np.arange(len(h))
        ell = [quad(lambda sigma: 1.0 - math.exp(-2.0 * (t - sigma)), a, a + b, epsabs=1e-15, epsrel=1e-13)[0]
               for a, b in zip(start, h)]
        return t - (start + h / 2), ell

    assert s.lengths is s.lengths and s.age is s.age, "the grid of an unchanged state is computed again"
    for change in ("t", "h"):
        if change == "t":
            s.t = 0.9  # the same segments, later
        else:
            s.h = s.h * np.linspace(0.5, 1.0, s.n)  # other segments, the same time
        age, ell = expected(s.t, s.h)
        np.testing.assert_allclose(s.age, age, rtol=0, atol=1e-15, err_msg=f"{change} reassigned")
        np.testing.assert_allclose(s.lengths, ell, rtol=1e-12, atol=1e-15, err_msg=f"{change} reassigned")


def test_the_decay_is_numpy_s_exp_of_the_grid_kept_for_the_last_beta_and_follows_the_grid():
    """e^{-beta (t - sigma)} at the segment middles: numpy's exp of -beta times the age, the same array
    while neither the grid nor beta changes, computed anew after t or h is reassigned or for another
    beta (a copy of the stem shares it until its own grid changes)."""
    s = stem(0.75, alpha=2.0)
    decay = s.decay(1.5)
    np.testing.assert_array_equal(decay, np.exp(-1.5 * s.age))
    assert s.decay(1.5) is decay, "the decay of an unchanged state is computed again"
    np.testing.assert_array_equal(s.decay(0.5), np.exp(-0.5 * s.age))
    half = copy.copy(s)
    half.grow(0.8)
    np.testing.assert_array_equal(half.decay(0.5), np.exp(-0.5 * half.age))
    np.testing.assert_array_equal(s.decay(0.5), np.exp(-0.5 * s.age))  # the original keeps its own
    for change in ("t", "h"):
        if change == "t":
            s.t = 0.9
        else:
            s.h = s.h * np.linspace(0.5, 1.0, s.n)
        np.testing.assert_array_equal(s.decay(0.5), np.exp(-0.5 * s.age), err_msg=f"{change} reassigned")
