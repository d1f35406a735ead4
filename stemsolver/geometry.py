"""Vector algebra shared by the planar (d = 2) and spatial (d = 3) models.

In the plane a rotation vector is a scalar (the component along the normal of
the plane, counter-clockwise positive) and the cross product of two vectors is
the scalar ``a1 b2 - a2 b1``.  With these conventions every formula of the paper
reads the same in 2D and 3D; only the functions below know the dimension.  The
plane is the vertical plane (x, z) of space: the point (x, y) is (x, 0, y) and the
rotation w is the vector (0, -w, 0), so a planar scene run in 3D gives the 2D
curve to rounding (tests/spatial/test_planar.py).
"""
import numpy as np


def up(dim: int) -> np.ndarray:
    """The unit vector e_3 of the paper (vertical, pointing up): e_2 in the plane."""
    e = np.zeros(dim)
    e[-1] = 1.0
    return e


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b over the last axis: a scalar in 2D, a vector in 3D."""
    if a.shape[-1] == 2:
        return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return np.cross(a, b)


def spin(w: np.ndarray, v: np.ndarray) -> np.ndarray:
    """w x v for a rotation vector w (a scalar field in 2D) acting on vectors v."""
    if v.shape[-1] == 2:
        return w[..., None] * np.stack((-v[..., 1], v[..., 0]), axis=-1)
    return np.cross(w, v)


def rotate(v: np.ndarray, w: np.ndarray) -> np.ndarray:
    """R[w] v, the exact rotation (R) of the vectors v by the rotation vectors w.

    In 2D a rotation by the angle w; in 3D Rodrigues' formula for exp of the
    skew matrix of w.  Lengths are preserved to rounding.
    """
    if v.shape[-1] == 2:
        c, s = np.cos(w), np.sin(w)
        return np.stack((c * v[..., 0] - s * v[..., 1], s * v[..., 0] + c * v[..., 1]), axis=-1)
    theta = np.linalg.norm(w, axis=-1)
    safe = np.where(theta > 0, theta, 1.0)
    axis = w / safe[..., None]
    c, s = np.cos(theta)[..., None], np.sin(theta)[..., None]
    along = np.sum(axis * v, axis=-1)[..., None]
    return v * c + np.cross(axis, v) * s + axis * along * (1 - c)


def rotation_norm(w: np.ndarray) -> np.ndarray:
    """|w| for rotation vectors (absolute value of the angle in 2D)."""
    return np.abs(w) if w.ndim == 1 else np.linalg.norm(w, axis=-1)
