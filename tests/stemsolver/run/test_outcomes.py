"""The outcome measures of :mod:`stemsolver.run.outcomes` on curves whose answers are known by construction."""
from __future__ import annotations

import numpy as np
import pytest

from stemsolver import Capsule, Disc, HalfPlane
from stemsolver.run.outcomes import NEAR, outcome_measures

DISC = Disc((0.0, 1.5), 0.5)


def arc(center, radius, start, stop, n=400) -> np.ndarray:
    """Points on a circle from angle start to stop (counter-clockwise if stop > start)."""
    a = np.linspace(start, stop, n)
    return np.asarray(center) + radius * np.column_stack((np.cos(a), np.sin(a)))


def segment(a, b, n=100) -> np.ndarray:
    return np.linspace(a, b, n)


def lift(P: np.ndarray) -> np.ndarray:
    """The plane (x, y) as the vertical plane (x, z) of space."""
    return np.column_stack((P[:, 0], np.zeros(len(P)), P[:, 1]))


@pytest.mark.parametrize("turns", [1.0, -1.0, 1.5])
def test_a_loop_around_the_disc_winds_by_its_angle(turns):
    P = arc(DISC.center, DISC.radius + 0.5 * NEAR, -np.pi / 2, -np.pi / 2 + turns * 2 * np.pi)
    out = outcome_measures(P, (DISC,))
    assert out["winding_0"] == pytest.approx(turns * 2 * np.pi, rel=1e-12)
    polygon = np.linalg.norm(np.diff(P, axis=0), axis=1).sum()
    assert out["contact_arc_0"] == pytest.approx(polygon, rel=1e-12)
    assert out["tip_distance_0"] == pytest.approx(0.5 * NEAR, rel=1e-12)
    assert out["clings_0"] and out["curls_0"]


def test_a_stem_far_from_the_disc_neither_winds_nor_clings():
    P = segment((-1.0, 0.0), (-1.0, 3.0))
    out = outcome_measures(P, (DISC,))
    assert out["winding_0"] == 0.0 and out["contact_arc_0"] == 0.0
    assert not out["clings_0"] and not out["curls_0"]
    assert out["tip_distance_0"] == pytest.approx(np.hypot(1.0, 1.5) - 0.5)


def test_half_a_turn_that_lets_go_does_not_curl():
    wound = arc(DISC.center, DISC.radius + 0.5 * NEAR, -np.pi / 2, 0.6 * np.pi)
    P = np.concatenate((wound, segment(wound[-1], wound[-1] + (-2.0, 0.0))[1:]))
    out = outcome_measures(P, (DISC,))
    assert out["winding_0"] >= np.pi and not out["clings_0"] and not out["curls_0"]


@pytest.mark.parametrize("x,side", [(-0.7, "left"), (0.7, "right")])
def test_pass_side_is_the_side_at_the_centre_height(x, side):
    assert outcome_measures(segment((0.0, 0.0), (x, 3.0)), (DISC,))["pass_side_0"] == side
    assert outcome_measures(segment((0.0, 0.0), (x, 1.0)), (DISC,))["pass_side_0"] == "none"


@pytest.mark.parametrize("x,side", [(-0.7, "left"), (0.7, "right")])
@pytest.mark.parametrize("bend", [1.0, -1.0])
def test_pass_turn_is_the_turn_while_passing(x, side, bend):
    """x = x0 - bend (y - 1.5)^2 has curvature of the sign of bend: a left turn for bend > 0."""
    y = np.linspace(0.0, 3.0, 301)
    out = outcome_measures(np.column_stack((x - bend * 0.3 * (y - 1.5) ** 2, y)), (DISC,))
    assert out["pass_side_0"] == side
    assert np.sign(out["pass_turn_0"]) == bend


def test_tip_turn_counts_full_turns():
    """A stem that makes one counter-clockwise loop and goes on upwards: its tip points the
    same way as at the start, and it has turned by 2 pi."""
    initial = segment((0.0, 0.0), (0.0, 1.0))
    loop = arc((-0.3, 1.0), 0.3, 0.0, 2 * np.pi)
    P = np.concatenate((initial[:-1], loop[:-1], segment(loop[-1], (0.0, 2.0))))
    assert outcome_measures(P, (DISC,), initial=initial)["tip_turn"] == pytest.approx(2 * np.pi, abs=1e-9)


def test_the_plane_embedded_in_space_gives_the_same_numbers():
    wound = arc(DISC.center, DISC.radius + 0.5 * NEAR, -np.pi, 0.8 * np.pi)
    P = np.concatenate((segment((-0.7, 0.0), wound[0])[:-1], wound))
    initial = segment((-0.7, 0.0), (-0.7, 0.5))
    planar = outcome_measures(P, (DISC,), initial=initial)
    spatial = outcome_measures(lift(P), (Disc((0.0, 0.0, 1.5), 0.5),), initial=lift(initial))
    assert planar.keys() == spatial.keys()
    for key, value in planar.items():
        assert spatial[key] == (pytest.approx(value, rel=1e-12, abs=1e-12) if isinstance(value, float) else value), key


def test_a_half_plane_has_no_centre_measures():
    P = segment((0.0, 0.0), (0.05, 1.0))
    out = outcome_measures(P, (HalfPlane((0.1, 0.0), (-1.0, 0.0)),))
    assert np.isnan(out["winding_0"]) and np.isnan(out["pass_turn_0"])
    assert out["pass_side_0"] == "none" and not out["curls_0"]
    assert out["tip_distance_0"] == pytest.approx(0.05) and out["clings_0"]
    assert out["contact_arc_0"] == pytest.approx(np.hypot(0.05, 1.0))


@pytest.mark.parametrize("turns", [1.0, 2.5])
def test_a_helix_around_an_inclined_branch_winds_about_the_branch_axis(turns):
    """In 3D the winding about a capsule is taken about its own axis b - a: a helix of
    `turns` turns around an inclined branch winds by 2 pi turns (its sign: right-handed
    about b - a is positive)."""
    a, b = np.array([0.5, 0.0, 1.0]), np.array([0.5 + np.cos(1.0), 0.0, 1.0 + np.sin(1.0)])
    axis = (b - a) / np.linalg.norm(b - a)
    e1 = np.array([0.0, 1.0, 0.0])
    e2 = np.cross(axis, e1)
    theta = np.linspace(0.0, 2 * np.pi * turns, 801)
    along = np.linspace(0.2, 0.8, theta.size)[:, None] * (b - a)
    helix = a + along + 0.35 * (np.cos(theta)[:, None] * e1 + np.sin(theta)[:, None] * e2)
    P = np.concatenate((np.zeros((1, 3)), helix))
    out = outcome_measures(P, (Capsule(tuple(a), tuple(b), 0.3),))
    assert out["winding_0"] == pytest.approx(2 * np.pi * turns, rel=1e-3)
