"""Curves compared at equal arc length (``stemsolver.geometry.curves``), against hand-computed polygons."""
from __future__ import annotations

import numpy as np
import pytest

from stemsolver.geometry.curves import arc_length, curve_distance

L_SHAPE = np.array([[0.0, 0.0], [3.0, 4.0], [3.0, 6.0]])  # segments of length 5 and 2


def test_arc_length_sums_the_segment_lengths_from_the_first_node():
    np.testing.assert_array_equal(arc_length(L_SHAPE), [0.0, 5.0, 7.0])
    assert arc_length(L_SHAPE[:1]).tolist() == [0.0]


def test_a_curve_is_at_distance_zero_from_itself_sampled_finer():
    finer = np.vstack([np.linspace(L_SHAPE[0], L_SHAPE[1], 6), np.linspace(L_SHAPE[1], L_SHAPE[2], 5)[1:]])
    assert curve_distance(L_SHAPE, finer) == pytest.approx(0.0, abs=1e-14)
    assert curve_distance(finer, L_SHAPE) == pytest.approx(0.0, abs=1e-14)


def test_a_shifted_curve_is_at_the_distance_of_the_shift():
    assert curve_distance(L_SHAPE + [0.5, -1.2], L_SHAPE) == pytest.approx(1.3, rel=1e-14)


def test_points_are_paired_by_arc_length_not_by_index():
    """A straight curve along x against the same length along y: at arc length s they are
    s sqrt 2 apart, the most at the end (their nodes are at other arc lengths)."""
    along_x = np.column_stack((np.linspace(0.0, 2.0, 3), np.zeros(3)))
    along_y = np.column_stack((np.zeros(5), np.linspace(0.0, 2.0, 5)))
    assert curve_distance(along_x, along_y) == pytest.approx(2.0 * np.sqrt(2.0), rel=1e-14)


def test_a_shorter_curve_is_held_at_its_end():
    """Beyond the end of P (length 1) P_ref (length 3, the same line) is compared with P's end."""
    short = np.array([[0.0, 0.0], [1.0, 0.0]])
    long = np.array([[0.0, 0.0], [1.0, 0.0], [3.0, 0.0]])
    assert curve_distance(short, long) == pytest.approx(2.0, rel=1e-14)
