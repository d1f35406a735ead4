"""The direction of the first cells grown after t0: the initial curve's tip tangent (ic4), (Pex).

A curve given as a parametrisation gives its derivative at the end; a polygon (a state
built from tangents alone) the second-order one-sided estimate from its last two
segments.  Each is checked against the tangent of the curve written out here.
"""
from __future__ import annotations

import numpy as np
import pytest

from stemsolver import CurveStem, Model, Scene, Simulation, SolverOptions, StraightStem
from stemsolver.problem.paper import parabola
from stemsolver.problem.stem import Stem, polygon_tip

RADIUS, RISE = 0.3, 0.6  # a helix about the vertical, its rise per radian
SPEED = np.hypot(RADIUS, RISE)


def helix(u):
    return np.stack((RADIUS * np.sin(u), RADIUS * (1 - np.cos(u)), RISE * u), axis=1)


def helix_tangent(u):
    u = np.atleast_1d(u)
    return np.stack((RADIUS * np.cos(u), RADIUS * np.sin(u), np.full_like(u, RISE)), axis=1) / SPEED


@pytest.mark.parametrize("y1", [1.0, 0.7])
def test_the_tip_tangent_of_a_graph_is_its_derivative_at_the_end(y1):
    """x = 1 - (y - 1)^2 up to y1: the tangent (2 (1 - y1), 1) / |.|, vertical at y1 = 1."""
    expected = np.array([2 * (1 - y1), 1.0]) / np.hypot(2 * (1 - y1), 1.0)
    np.testing.assert_allclose(CurveStem(parabola, 0.0, y1).tip_tangent(), expected, rtol=0, atol=1e-9)


def test_the_tip_tangent_of_a_space_curve_is_its_derivative_at_the_end():
    np.testing.assert_allclose(CurveStem(helix, 0.0, 2.5).tip_tangent(), helix_tangent(2.5)[0], rtol=0, atol=1e-9)


@pytest.mark.parametrize("direction", [(1.0, 2.0), (0.3, -0.4, 1.2)])
def test_a_straight_stem_continues_its_own_direction(direction):
    stem = StraightStem(0.35, direction)
    k, _ = stem.discretize(0.1)
    np.testing.assert_array_equal(stem.tip_tangent(), k[-1])


@pytest.mark.parametrize("ds", [0.2, 0.12])
def test_the_last_segment_takes_the_tangent_at_the_middle_of_the_whole_segment(ds):
    """The helix 2.5 / SPEED long: the whole segments at their middles, the last one (shorter than
    ds, the growth completes it) at the middle of [s_n, s_n + ds] on the curve continued straight
    along its tip tangent: the curve's tangent there when it lies before the tip, else the tip's."""
    stem = CurveStem(helix, 0.0, 2.5)
    k, h = stem.discretize(ds)
    length = 2.5 * SPEED
    middles = np.arange(len(h)) * ds + ds / 2
    assert h[-1] < ds and h.sum() == pytest.approx(length, abs=1e-8)
    expected = np.where(middles[:, None] < length, helix_tangent(np.minimum(middles, length) / SPEED),
                        helix_tangent(2.5))
    np.testing.assert_allclose(k, expected, rtol=0, atol=1e-8)
    assert (middles[-1] < length) == (ds == 0.12)  # both cases: the middle before (0.12) and beyond (0.2) the tip


def angle(s):
    """The tangent's angle of a curve whose curvature grows along it: phi = pi/2 + s/2 + 2 s^2 / 5."""
    return np.pi / 2 + s / 2 + 0.4 * s ** 2


def curved_polygon(ds: float, length: float) -> tuple[np.ndarray, np.ndarray]:
    """That curve from s = 0 to the given length, as segments of ds (the last shorter) with the
    tangent at each segment's middle."""
    h = np.full(int(np.ceil(length / ds - 1e-9)), ds)
    h[-1] = length - ds * (len(h) - 1)
    middle = np.cumsum(h) - h / 2
    return np.column_stack((np.cos(angle(middle)), np.sin(angle(middle)))), h


@pytest.mark.parametrize("length", [1.2, 1.23], ids=["whole-segments", "short-last-segment"])
def test_a_polygon_s_tip_tangent_is_second_order(length):
    """The estimate is within the bound of linear extrapolation from the last two middles m_{n-1},
    m_n, |e| <= sqrt(2) / 2 max|k''| (L - m_n)(L - m_{n-1}), |k''| <= phi'' + phi'^2, doubled by
    the normalisation; with whole segments its error falls by 4 per halving of ds, that of the
    last segment's tangent alone (half a segment back) by 2."""
    exact = np.array([np.cos(angle(length)), np.sin(angle(length))])
    bend = 0.8 + (0.5 + 0.8 * length) ** 2
    estimate, last = [], []
    for ds in (0.04, 0.02, 0.01, 0.005):
        k, h = curved_polygon(ds, length)
        tip = Stem(k, h, ds).k_ext
        assert np.linalg.norm(tip) == pytest.approx(1.0, abs=1e-15)
        back = h[-1] / 2, h[-1] + h[-2] / 2  # L - m_n, L - m_{n-1}
        assert np.linalg.norm(tip - exact) <= np.sqrt(2) * bend * back[0] * back[1]
        estimate.append(np.linalg.norm(tip - exact))
        last.append(np.linalg.norm(k[-1] - exact))
    if length == 1.2:
        np.testing.assert_allclose(np.log2(np.array(estimate[:-1]) / estimate[1:]), 2.0, atol=0.1)
        np.testing.assert_allclose(np.log2(np.array(last[:-1]) / last[1:]), 1.0, atol=0.1)


@pytest.mark.parametrize("n", [2, 5])
def test_the_tip_tangent_of_a_polygon_is_the_line_through_its_last_two_middles_at_the_tip(n):
    """``polygon_tip`` against numpy's line through (arc length, tangent) at the last two segment middles,
    evaluated at the tip and normalised, on a polygon that turns by 0.1-0.3 rad a segment, of unequal
    segments, the last the shortest (a grid's tip): two segments already give the estimate."""
    rng = np.random.default_rng(n)
    angle = np.cumsum(rng.uniform(0.1, 0.3, n))
    k = np.column_stack((np.cos(angle), np.sin(angle)))
    lengths = rng.uniform(0.05, 0.2, n)
    lengths[-1] = 0.03
    middle = np.cumsum(lengths) - lengths / 2
    slope, at_zero = np.polyfit(middle[-2:], k[-2:], 1)
    tip = slope * lengths.sum() + at_zero
    np.testing.assert_allclose(polygon_tip(k, lengths), tip / np.linalg.norm(tip), rtol=0, atol=1e-14)


@pytest.mark.parametrize("k", [np.tile([0.6, 0.8], (5, 1)), np.array([[0.0, 0.0, 1.0]])], ids=["straight", "one-segment"])
def test_a_straight_polygon_continues_its_last_segment(k):
    np.testing.assert_array_equal(polygon_tip(k, np.full(len(k), 0.1)), k[-1])


@pytest.mark.parametrize("stem", [CurveStem(parabola, 0.0, 1.0), CurveStem(helix, 0.0, 2.5), StraightStem(0.3, (1.0, 1.0))],
                         ids=["parabola", "helix", "straight"])
def test_a_run_starts_growing_along_the_initial_stem_s_tip_tangent(stem):
    sim = Simulation(Scene(stem), Model(), SolverOptions(ds=0.05, T=2.0))
    np.testing.assert_array_equal(sim.stem.k_ext, stem.tip_tangent())
    sim.step()
    assert sim.stem.k_ext @ stem.tip_tangent() > np.cos(0.1)  # one step turns it by dt |I| only
