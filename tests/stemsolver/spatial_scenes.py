"""Helpers of the 3D tests: planar scenes lifted to the vertical plane (x, z) of
space, and the winding of a curve about a branch axis."""
from __future__ import annotations

import numpy as np

from stemsolver import Capsule, CurveStem, Disc, HalfPlane, Scene, StraightStem
from stemsolver.run.outcomes import signed_angles


def lift_point(p) -> tuple[float, ...]:
    """The plane's (x, y) as the point (x, 0, y) of the vertical plane (x, z)."""
    return (float(p[0]), 0.0, float(p[1]))


def lift_obstacle(obstacle):
    if isinstance(obstacle, Disc):
        return Disc(lift_point(obstacle.center), obstacle.radius)
    if isinstance(obstacle, Capsule):
        return Capsule(lift_point(obstacle.a), lift_point(obstacle.b), obstacle.radius)
    if isinstance(obstacle, HalfPlane):
        return HalfPlane(lift_point(obstacle.point), lift_point(obstacle.normal))
    raise TypeError(f"no lift for {obstacle!r}")


def lift_scene(scene: Scene) -> Scene:
    """The planar scene embedded in the vertical plane (x, z) of space."""
    stem = scene.stem
    if isinstance(stem, StraightStem):
        lifted = StraightStem(stem.length, lift_point(stem.direction))
    else:
        lifted = CurveStem(lambda u, c=stem.curve: c(u)[:, [0, 0, 1]] * np.array([1.0, 0.0, 1.0]), stem.u0, stem.u1)
    return Scene(lifted, tuple(lift_obstacle(o) for o in scene.obstacles))


def axis_winding(P: np.ndarray, branch: Capsule, near: float) -> tuple[float, float]:
    """(turns, axial advance) of the part of P within ``near`` of the branch.

    Turns: the signed angle swept about the branch axis b - a by P - a over the
    consecutive nodes both within ``near``, over 2 pi.  Axial advance: the spread
    of (P - a) . u over those nodes, u the unit axis.
    """
    a, b = np.asarray(branch.a), np.asarray(branch.b)
    u = (b - a) / np.linalg.norm(b - a)
    close = branch.sdist(P)[0] <= near
    band = close[:-1] & close[1:]
    r = P - a
    turns = signed_angles(r[:-1][band], r[1:][band], u).sum() / (2 * np.pi)
    along = r[close] @ u
    return float(turns), float(np.ptp(along)) if along.size else 0.0
