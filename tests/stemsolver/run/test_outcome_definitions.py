"""The outcome measures at the edges of their definitions (``stemsolver.run.outcomes`` docstring).

Polylines built so that each measure has a value known by construction: where the
stem first reaches the centre's height between two nodes (linear interpolation),
which tangent turns count towards ``pass_turn`` (those from the node that first
reaches the centre's height to the node that first reaches the top, nothing
before or after), the band's ``<=`` at exactly ``near``, a winding of exactly pi,
and signed angles about an axis of any length, against an angle computed in an
orthonormal basis of the plane orthogonal to it.
"""
from __future__ import annotations

import numpy as np
import pytest

from stemsolver import Capsule, Disc, HalfPlane
from stemsolver.run.outcomes import outcome_measures, pass_side, pass_turn, signed_angles

C = np.array([0.0, 1.5])
DISC = Disc(tuple(C), 0.5)  # its top is at height 2.0


def polyline(turns: list[float], lengths: list[float], start=(0.0, 0.0), heading: float = np.pi / 2) -> np.ndarray:
    """Nodes of a polyline whose i-th segment turns by turns[i] (rad, left positive) from the one before."""
    P = [np.asarray(start, dtype=float)]
    for turn, length in zip(turns, lengths):
        heading += turn
        P.append(P[-1] + length * np.array([np.cos(heading), np.sin(heading)]))
    return np.array(P)


@pytest.mark.parametrize("offset, side", [(-0.01, "left"), (0.01, "right")])
def test_pass_side_interpolates_between_the_nodes_around_the_centre_height(offset, side):
    """The stem crosses the centre's height 1.5 three eighths of the way from a node at height 1.2
    to one at 2.0, on either side of c_x, at x = c_x + offset; before and after it bends away."""
    P = np.array([[1.0, 0.0], [offset - 0.3, 1.2], [offset + 0.5, 2.0], [-2.0, 3.0]]) + [C[0], 0.0]
    assert pass_side(P, C) == side
    lifted = np.column_stack((P[:, 0], np.full(len(P), 5.0), P[:, 1]))  # 3D: the height is z, not y
    assert pass_side(lifted, np.array([C[0], -3.0, C[1]])) == side


@pytest.mark.parametrize("root_x, side", [(0.1, "right"), (-0.1, "left")])
def test_a_stem_rooted_above_the_centre_passes_on_the_side_of_its_root(root_x, side):
    P = np.array([[root_x, 2.0], [-root_x * 20, 2.5], [2.0, 3.0]])
    assert pass_side(P, C) == side
    assert pass_side(P, C + [0.0, 0.5]) == side, "a root exactly at the centre's height has reached it"


def test_pass_side_none_below_and_a_node_exactly_at_the_height_decides():
    assert pass_side(np.array([[0.0, 0.0], [1.0, 1.4]]), C) == "none"
    assert pass_side(np.array([[0.5, 0.0], [-0.2, 1.5], [0.8, 3.0]]), C) == "left"
    assert pass_side(np.array([[-0.5, 0.0], [0.2, 1.5], [-0.8, 3.0]]), C) == "right"


def incoming_turn(P: np.ndarray, j0: int, j1: int) -> float:
    """The rotation from the tangent of the segment that ends at node j0 (the first one when j0 = 0)
    to the one that ends at node j1, unwrapped along the segments in between."""
    k = np.diff(P, axis=0)
    heading = np.unwrap(np.arctan2(k[:, 1], k[:, 0]))
    return float(heading[j1 - 1] - heading[max(j0 - 1, 0)])


def test_pass_turn_counts_the_turns_from_the_centre_height_to_the_top_only():
    """Turns before the centre's height and after the top are not counted."""
    turns = [0.0, 0.3, -0.2, 0.15, 0.25, -0.1, 0.4, 0.5, -0.3, 0.2]
    P = polyline(turns, [0.4] * len(turns))
    heights = P[:, 1]
    for top in (2.0, 2.6):
        j0, j1 = int(np.argmax(heights >= 1.5)), int(np.argmax(heights >= top))
        assert 1 < j0 < j1 < len(P) - 2
        assert pass_turn(P, C, top) == pytest.approx(incoming_turn(P, j0, j1), abs=1e-12)
        assert pass_turn(P, C, top) == pytest.approx(sum(turns[j0:j1]), abs=1e-12)
    assert outcome_measures(P, (DISC,))["pass_turn_0"] == pytest.approx(pass_turn(P, C, 2.0), abs=1e-15)
    lifted = np.column_stack((P[:, 0], np.full(len(P), 5.0), P[:, 1]))  # the plane (x, z) of space
    assert pass_turn(lifted, np.array([C[0], -3.0, C[1]]), 2.0) == pytest.approx(pass_turn(P, C, 2.0), abs=1e-12)
    assert pass_turn(P, C, 10.0) == pytest.approx(incoming_turn(P, j0, len(P) - 1), abs=1e-12), \
        "never the top: up to the tip"


def test_pass_turn_with_nodes_exactly_at_the_centre_height_and_the_top():
    # turns: right by pi/4 at node 2 (height 1.5), left by pi/4 at nodes 3 (2.0) and 4 (2.5), right at 5
    P = np.array([[0.0, 0.0], [0.0, 1.0], [0.0, 1.5], [0.5, 2.0], [0.5, 2.5], [0.0, 3.0], [0.0, 3.5]])
    assert pass_turn(P, C, 2.0) == pytest.approx(-np.pi / 4, abs=1e-12)
    assert pass_turn(P, C, 2.5) == pytest.approx(0.0, abs=1e-12)
    assert pass_turn(P, C, 3.0) == pytest.approx(np.pi / 4, abs=1e-12)
    assert pass_turn(P, C, 10.0) == pytest.approx(0.0, abs=1e-12)
    for top in (2.0, 2.5, 3.0, 10.0):
        j1 = int(np.argmax(P[:, 1] >= top)) if top <= 3.5 else len(P) - 1
        assert pass_turn(P, C, top) == pytest.approx(incoming_turn(P, 2, j1), abs=1e-12)
    Q = np.array([[0.0, 1.0], [0.0, 1.5], [0.5, 2.0], [0.5, 3.0]])  # the first node after the root reaches 1.5
    assert pass_turn(Q, C, 2.0) == pytest.approx(-np.pi / 4, abs=1e-12)
    assert pass_turn(Q, C, 2.5) == pytest.approx(0.0, abs=1e-12)
    assert pass_turn(Q[1:], C, 2.5) == pytest.approx(np.pi / 4, abs=1e-12), "rooted at the height"
    assert np.isnan(pass_turn(P[:2], C, 2.0))


def plane_angle(u: np.ndarray, v: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """The angle from u to v about axis, in an orthonormal basis (e1, e2) of the plane orthogonal to it."""
    a = axis / np.linalg.norm(axis)
    e1 = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(a, e1)
    turn = np.arctan2(v @ e2, v @ e1) - np.arctan2(u @ e2, u @ e1)
    return (turn + np.pi) % (2 * np.pi) - np.pi


def test_signed_angles_about_an_axis_of_any_length_see_only_the_projections():
    rng = np.random.default_rng(3)
    u, v = rng.normal(size=(200, 3)), rng.normal(size=(200, 3))
    for axis in (np.array([0.3, -2.0, 0.7]), np.array([0.0, 0.0, 5.0]), np.array([0.1, 0.2, -0.05])):
        np.testing.assert_allclose(signed_angles(u, v, axis), plane_angle(u, v, axis), atol=1e-12)
        np.testing.assert_allclose(signed_angles(u, v, -axis), -plane_angle(u, v, axis), atol=1e-12)


def test_the_winding_about_a_long_branch_is_about_its_axis():
    a, b = np.array([0.0, 0.0, 0.0]), np.array([0.0, 3.0, 4.0])  # |b - a| = 5
    axis = (b - a) / 5.0
    e1 = np.array([1.0, 0.0, 0.0])
    e2 = np.cross(axis, e1)
    theta = np.linspace(0.0, 3 * np.pi, 600)
    along = np.linspace(0.1, 0.9, theta.size)[:, None] * (b - a)
    P = a + along + 0.4 * (np.cos(theta)[:, None] * e1 + np.sin(theta)[:, None] * e2)
    out = outcome_measures(P, (Capsule(tuple(a), tuple(b), 0.3),))
    assert out["winding_0"] == pytest.approx(3 * np.pi, rel=1e-9)


def test_every_signed_measure_is_taken_about_the_given_axis_in_space():
    """Turning the axis of the signed angles around flips the sign of the winding, pass turn and tip turn."""
    theta = np.linspace(np.pi, -0.6 * np.pi, 200)  # clockwise from the left, over the top
    wound = np.column_stack((0.7 * np.cos(theta), 0.7 * np.sin(theta) + 1.5))
    P = np.concatenate((np.column_stack((np.full(20, -0.7), np.linspace(0.0, 1.5, 20, endpoint=False))), wound))
    lifted = np.column_stack((P[:, 0], np.zeros(len(P)), P[:, 1]))
    initial = np.array([[0.0, 0.0, 0.0], [0.3, 0.0, 1.0]])  # its root tangent differs from the final one
    ball = (Disc((0.0, 0.0, 1.5), 0.6),)
    default = outcome_measures(lifted, ball, initial=initial)
    flipped = outcome_measures(lifted, ball, initial=initial, axis=(0.0, 2.0, 0.0))
    for key in ("winding_0", "pass_turn_0", "tip_turn"):
        assert abs(default[key]) > 0.5, key
        assert flipped[key] == pytest.approx(-default[key], rel=1e-12), key


def test_the_band_and_clinging_include_exactly_near_and_a_winding_of_exactly_pi_curls():
    ground = (HalfPlane((0.0, 0.0), (1.0, 0.0)),)  # Phi = x
    P = np.array([[0.25, 0.0], [0.25, 1.0], [0.5, 1.5], [0.25, 2.0]])
    out = outcome_measures(P, ground, near=0.25)
    assert out["tip_distance_0"] == 0.25 and out["clings_0"]
    assert out["contact_arc_0"] == 1.0, "the segment with both ends at exactly near is in the band"
    c = np.array([2.0, 3.0])
    half = c + np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0]])
    out = outcome_measures(half, (Disc(tuple(c), 0.875),))
    assert out["winding_0"] == np.pi and out["clings_0"] and out["curls_0"]
