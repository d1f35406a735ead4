"""Measurable outcomes of a grown stem against the obstacles (Section 7).

The paper states its outcomes in words ("bends to the left", "curls around the
smaller disc", "fails to cling"); this module turns them into numbers computed
from the final curve P, the nodes (n + 1, d) of the grown part, and the
obstacles of the scene.  Obstacle i contributes the flat keys

``tip_distance_i``
    Phi_i(P_n), the signed distance (sdist) of the tip to obstacle i.
``contact_arc_i``
    the arc length of the *band segments* of obstacle i: the segments whose two
    end nodes both lie within ``near`` of the obstacle (Phi_i <= near).
``winding_i``
    the signed angle, in radians, swept by P_j - c_i over the band segments:
    the sum over those segments of the angle from P_j - c_i to P_{j+1} - c_i,
    each in (-pi, pi], counter-clockwise positive.  c_i is the obstacle's
    centre, :meth:`~stemsolver.shapes.base.Obstacle.winding_center` (disc/ball:
    its centre; box: its centre; capsule: the midpoint of its axis).  The stem wraps once around a disc when |winding_i| = 2 pi.
``clings_i``
    the tip is within ``near`` of obstacle i at the final time:
    tip_distance_i <= near.
``curls_i``
    clings_i and |winding_i| >= pi: the stem holds on to the obstacle and has
    wound at least half-way around it.
``pass_side_i``
    ``"left"`` or ``"right"``: whether the stem lies at x < c_x or x > c_x
    (x the first coordinate, linearly interpolated between nodes) where it
    first reaches the centre's height (the last coordinate, y in 2D, z in
    3D); ``"none"`` if it never reaches that height.
``pass_turn_i``
    the direction in which the stem turns as it passes the obstacle: the net
    rotation (rad, counter-clockwise positive, so > 0 is a left turn) of the
    tangent of P between the node where it first reaches the centre's height
    and the node where it first reaches the obstacle's top (the upper bound of
    its last coordinate; the tip if it never does); NaN if it never reaches
    the centre's height.

The band width ``near`` defaults to NEAR = 0.2: behind its tip a vine wound
around a disc is released by the push-out and lies up to about 0.15 off the
boundary (Simulation 2, gamma = 4), still plainly wound around it.

A shape without a centre (a half-plane, a union) has: its ``winding_i`` and ``pass_turn_i``
are NaN, its ``pass_side_i`` is ``"none"`` and its ``curls_i`` is False; the distance-based
keys are computed as for any shape.

With the initial curve, ``tip_turn`` is the net rotation (rad, counter-clockwise
positive) of the tip tangent from the initial to the final time: the tangent
angle unwrapped along the final curve from its root to its tip, minus the same
along the initial curve.  Unwrapping along the curve counts full turns (a curl
gives more than pi), provided the root tangent itself turned by less than pi.

In 3D the plane of the paper's (x, y) is the vertical plane (x, z), and signed
angles are taken about the horizontal ``axis`` (default -e_y, so that a planar
run embedded in (x, z) gives the same numbers as in 2D), after projecting the
vectors onto the plane orthogonal to it; the winding about a shape with an axis of its
own (:meth:`~stemsolver.shapes.base.Obstacle.winding_axis`: a capsule, a branch) is
taken about it, b - a.
"""
from __future__ import annotations

import numpy as np

NEAR = 0.2
AXIS_3D = (0.0, -1.0, 0.0)


def signed_angles(u: np.ndarray, v: np.ndarray, axis=AXIS_3D) -> np.ndarray:
    """The angle in (-pi, pi] from each row of u to the same row of v.

    Counter-clockwise positive in 2D; in 3D about ``axis`` after projecting u and
    v onto the plane orthogonal to it.
    """
    if u.shape[-1] == 2:
        return np.arctan2(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0], np.sum(u * v, axis=-1))
    a = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    u = u - np.outer(u @ a, a)
    v = v - np.outer(v @ a, a)
    return np.arctan2(np.cross(u, v) @ a, np.sum(u * v, axis=-1))


def unwrapped_tip_angle(P: np.ndarray, axis=AXIS_3D) -> float:
    """The tangent angle of the tip segment, unwrapped along the curve from the root.

    The root tangent's angle is measured from the horizontal x axis (in (-pi, pi]);
    the turns between consecutive segments are added to it.
    """
    k = np.diff(P, axis=0)
    x_axis = np.zeros_like(k[:1])
    x_axis[0, 0] = 1.0
    root = signed_angles(x_axis, k[:1], axis)[0]
    return float(root + signed_angles(k[:-1], k[1:], axis).sum())


def pass_side(P: np.ndarray, c: np.ndarray) -> str:
    """"left"/"right": the side x < c_x or x > c_x where P first reaches c's height."""
    height = P[:, -1] - c[-1]
    above = np.flatnonzero(height >= 0)
    if above.size == 0:
        return "none"
    j = above[0]
    if j == 0:
        x = P[0, 0]
    else:
        w = height[j - 1] / (height[j - 1] - height[j])
        x = P[j - 1, 0] + w * (P[j, 0] - P[j - 1, 0])
    return "left" if x < c[0] else "right"


def pass_turn(P: np.ndarray, c: np.ndarray, top: float, axis=AXIS_3D) -> float:
    """Net tangent rotation of P from where it first reaches c's height to where it first reaches ``top``."""
    reached = np.flatnonzero(P[:, -1] >= c[-1])
    if reached.size == 0:
        return float("nan")
    over = np.flatnonzero(P[:, -1] >= top)
    j0, j1 = reached[0], (over[0] if over.size else len(P) - 1)
    k = np.diff(P[max(j0 - 1, 0):j1 + 1], axis=0)
    return float(signed_angles(k[:-1], k[1:], axis).sum())


def outcome_measures(P: np.ndarray, obstacles: tuple, near: float = NEAR,
                     initial: np.ndarray | None = None, axis=AXIS_3D) -> dict[str, float | str | bool]:
    """The outcome quantities of the final curve P (n + 1, d) defined in the module docstring.

    Parameters
    ----------
    P : nodes of the grown part at the final time, P[0] the root and P[-1] the tip.
    obstacles : the scene's obstacles; keys carry their index i.
    near : the width of the band around each obstacle (same units as P).
    initial : nodes of the initial curve; when given, ``tip_turn`` is added.
    axis : the axis of signed angles in 3D.
    """
    P = np.asarray(P, dtype=float)
    seg = np.linalg.norm(np.diff(P, axis=0), axis=1)
    out: dict[str, float | str | bool] = {}
    for i, obstacle in enumerate(obstacles):
        phi = obstacle.sdist(P)[0]
        band = (phi[:-1] <= near) & (phi[1:] <= near)
        tip = float(phi[-1])
        clings = tip <= near
        c = obstacle.winding_center()
        if c is None:
            winding, side, turn = float("nan"), "none", float("nan")
        else:
            r = P - c
            winding = float(signed_angles(r[:-1][band], r[1:][band], obstacle.winding_axis(axis)).sum())
            side = pass_side(P, c)
            turn = pass_turn(P, c, float(obstacle.bounds()[1][-1]), axis)
        out[f"winding_{i}"] = winding
        out[f"tip_distance_{i}"] = tip
        out[f"contact_arc_{i}"] = float(seg[band].sum())
        out[f"clings_{i}"] = bool(clings)
        out[f"curls_{i}"] = bool(clings and abs(winding) >= np.pi)
        out[f"pass_side_{i}"] = side
        out[f"pass_turn_{i}"] = turn
    if initial is not None:
        out["tip_turn"] = unwrapped_tip_angle(P, axis) - unwrapped_tip_angle(np.asarray(initial, dtype=float), axis)
    return out
