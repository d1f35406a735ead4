"""Vector algebra shared by the planar (d = 2) and spatial (d = 3) models.

In the plane a rotation vector is a scalar (the component along the normal of
the plane, counter-clockwise positive) and the cross product of two vectors is
the scalar ``a1 b2 - a2 b1``.  With these conventions every formula of the paper
reads the same in 2D and 3D; only the functions below know the dimension.  The
plane is the vertical plane (x, z) of space: the point (x, y) is (x, 0, y) and the
rotation w is the vector (0, -w, 0), so a planar scene run in 3D gives the 2D
curve to rounding (tests/stemsolver/run/test_planar.py).

The rotations (R) and the arc-length sums (cumulative integrals at segment
middles, the nodes P from the tangents) are compiled kernels; the planar and the
spatial rotation are two kernels, so a planar run never compiles Rodrigues.
"""
import math

import numpy as np

from ..compiled.jit import kernel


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


SMALL_TURN = 0.05  # rad: below it the sine and cosine of an angle's change are Taylor polynomials
# The ratios of successive Taylor terms of cos d and sin d, d^2 times 1/((2i - 1) 2i) and 1/(2i (2i + 1)), as
# products: a division costs several multiplications, and the kernels take a cosine and sine per segment.
COS_RATIO = (1 / 2, 1 / 12, 1 / 30, 1 / 56)
SIN_RATIO = (1 / 6, 1 / 20, 1 / 42)
# |d| below which the polynomials to d^2 and d^3 (SHORT_TURN), to d^4 and d^5 (MEDIUM_TURN) truncate below 1e-17:
# d^4 / 24 and d^5 / 120, d^6 / 720 and d^7 / 5040.  A round changes most angles by far less than SMALL_TURN.
SHORT_TURN, MEDIUM_TURN = 1e-4, 4e-3


@kernel
def cos_sin_near(angle, ref, ref_cos, ref_sin):
    """cos and sin of ``angle`` by angle addition from a reference angle whose cosine and sine are
    known: with d = angle - ref, cos d and sin d are their Taylor polynomials when |d| < SMALL_TURN,
    of the least degree whose truncation is below 1e-17 (to d^2 and d^3 below SHORT_TURN, to d^4 and
    d^5 below MEDIUM_TURN, to d^8 and d^7 up to SMALL_TURN), in Horner form with the ratios of
    :data:`COS_RATIO` and :data:`SIN_RATIO`; the library's cos and sin of ``angle`` otherwise.  Scalars
    in and out, so the compiled callers inline it; d = 0 gives the reference exactly."""
    d = angle - ref
    size = abs(d)
    if size >= SMALL_TURN:
        return math.cos(angle), math.sin(angle)
    d2 = d * d
    if size < SHORT_TURN:
        cd = 1.0 - d2 * COS_RATIO[0]
        sd = d * (1.0 - d2 * SIN_RATIO[0])
    elif size < MEDIUM_TURN:
        cd = 1.0 - d2 * COS_RATIO[0] * (1.0 - d2 * COS_RATIO[1])
        sd = d * (1.0 - d2 * SIN_RATIO[0] * (1.0 - d2 * SIN_RATIO[1]))
    else:
        cd = 1.0 - d2 * COS_RATIO[0] * (1.0 - d2 * COS_RATIO[1] * (1.0 - d2 * COS_RATIO[2] * (1.0 - d2 * COS_RATIO[3])))
        sd = d * (1.0 - d2 * SIN_RATIO[0] * (1.0 - d2 * SIN_RATIO[1] * (1.0 - d2 * SIN_RATIO[2])))
    return ref_cos * cd - ref_sin * sd, ref_sin * cd + ref_cos * sd


@kernel
def near_turns(turns, ref):
    """The cosine and sine of each angle turns[l, 0] into turns[l, 1] and turns[l, 2], by
    :func:`cos_sin_near` from the reference row ref[l] (its angle, cosine and sine): a loop of its own,
    which carries no sum (:func:`stemsolver.pushout.sqp.iterate_plane`)."""
    for l in range(len(turns)):
        turns[l, 1], turns[l, 2] = cos_sin_near(turns[l, 0], ref[l, 0], ref[l, 1], ref[l, 2])


@kernel
def plane_turned(c, s, v0, v1):
    """The vector (v0, v1) turned by the angle of cosine c and sine s (scalars in and out)."""
    return c * v0 - s * v1, s * v0 + c * v1


@kernel
def turned_plane(w, v0, v1):
    """R[w] v in the plane for one vector (v0, v1) and the angle w (scalars in and out, so the
    compiled callers inline it), the cosine and sine by :func:`cos_sin_near` from the angle 0."""
    c, s = cos_sin_near(w, 0.0, 1.0, 0.0)
    return plane_turned(c, s, v0, v1)


@kernel
def rodrigues(w0, w1, w2, theta, c, s, v0, v1, v2):
    """R[w] v by Rodrigues' formula (R) for one vector v and rotation vector w, given theta = |w|,
    c = cos theta and s = sin theta (scalars in and out); R[0] v = v."""
    if theta == 0.0:
        return v0, v1, v2
    a0, a1, a2 = w0 / theta, w1 / theta, w2 / theta
    along, fold = a0 * v0 + a1 * v1 + a2 * v2, 1 - c
    return (v0 * c + (a1 * v2 - a2 * v1) * s + a0 * along * fold,
            v1 * c + (a2 * v0 - a0 * v2) * s + a1 * along * fold,
            v2 * c + (a0 * v1 - a1 * v0) * s + a2 * along * fold)


@kernel
def turned_space(w0, w1, w2, v0, v1, v2):
    """R[w] v in space by Rodrigues' formula (R) for one vector v and rotation vector w (scalars in
    and out), the cosine and sine of |w| by :func:`cos_sin_near` from the angle 0."""
    theta = math.sqrt(w0 ** 2 + w1 ** 2 + w2 ** 2)
    c, s = cos_sin_near(theta, 0.0, 1.0, 0.0)
    return rodrigues(w0, w1, w2, theta, c, s, v0, v1, v2)


@kernel
def rotate_plane(v, w):
    """R[w] v in the plane: each row of v (n, 2) turned by the angle w_i."""
    out = np.empty_like(v)
    for i in range(v.shape[0]):
        out[i, 0], out[i, 1] = turned_plane(w[i], v[i, 0], v[i, 1])
    return out


@kernel
def rotate_space(v, w):
    """R[w] v in space by Rodrigues' formula (R): rows of v (n, 3), rotation vectors w (n, 3)."""
    out = np.empty_like(v)
    for i in range(v.shape[0]):
        out[i, 0], out[i, 1], out[i, 2] = turned_space(w[i, 0], w[i, 1], w[i, 2], v[i, 0], v[i, 1], v[i, 2])
    return out


@kernel
def turn(k, k_ext, inner, total, dt):
    """k <- R[dt I] k on the segments (the first len(k) rows of I) and k_ext <- R[dt I_tip] k_ext:
    I of shape (m,) and I_tip a number in the plane, (m, 3) and (3,) in space (picked when the
    kernel is compiled)."""
    n = len(k)
    if inner.ndim == 1:
        return rotate_plane(k, dt * inner[:n]), rotate_plane(k_ext.reshape(1, 2), np.full(1, dt * total))[0]
    return rotate_space(k, dt * inner[:n]), rotate_space(k_ext.reshape(1, 3), (dt * total).reshape(1, 3))[0]


def rotate(v: np.ndarray, w: np.ndarray) -> np.ndarray:
    """R[w] v, the exact rotation (R) of the vectors v (n, d) by the rotation vectors w.

    In 2D a rotation by the angle w (n,) or (n, 1); in 3D Rodrigues' formula for exp of the
    skew matrix of w (n, 3).  Lengths are preserved to rounding.
    """
    v = np.ascontiguousarray(v, dtype=float)
    if v.shape[-1] == 2:
        return rotate_plane(v, np.ascontiguousarray(w, dtype=float).reshape(len(v)))
    return rotate_space(v, np.ascontiguousarray(w, dtype=float))


@kernel
def midpoint_sums(x, ell):
    """int_0^s of a piecewise-constant density x (n, r) over segments of length ell (n,):
    the integral at each segment's middle (n, r) and over all of them (r,)."""
    n, r = x.shape
    inner = np.empty((n, r))
    total = np.zeros(r)
    for q in range(r):
        running = 0.0
        for i in range(n):
            step = x[i, q] * ell[i]
            running += step
            inner[i, q] = running - step / 2
        total[q] = running
    return inner, total


@kernel
def middle(p, ell, k):
    """One coordinate of a segment's middle, p + ell k / 2 from its start p (scalars in and out)."""
    return p + 0.5 * ell * k


@kernel
def nodes_and_middles(k, ell, middles):
    """The nodes P at the segment ends (n + 1, d), P_0 = 0 and P_{i+1} = P_i + ell_i k_i, and with
    ``middles`` the segment middles M (n, d; else (0, d)), M_i = P_i + ell_i k_i / 2 (:func:`middle`), in
    one pass (the running sums in registers)."""
    n, d = k.shape
    P = np.empty((n + 1, d))
    M = np.empty((n if middles else 0, d))
    p0 = p1 = p2 = 0.0  # the running sums in numbers (registers), not read back from P
    P[0, 0], P[0, 1] = p0, p1
    if d == 3:
        P[0, 2] = p2
    for i in range(n):
        if middles:
            M[i, 0], M[i, 1] = middle(p0, ell[i], k[i, 0]), middle(p1, ell[i], k[i, 1])
            if d == 3:
                M[i, 2] = middle(p2, ell[i], k[i, 2])
        p0, p1 = p0 + ell[i] * k[i, 0], p1 + ell[i] * k[i, 1]
        P[i + 1, 0], P[i + 1, 1] = p0, p1
        if d == 3:
            p2 = p2 + ell[i] * k[i, 2]
            P[i + 1, 2] = p2
    return P, M


@kernel(inline=True)
def node_sums(k, ell):
    """P at the segment ends (n + 1, d): P_0 = 0, P_{i+1} = P_i + ell_i k_i (:func:`nodes_and_middles`)."""
    return nodes_and_middles(k, ell, False)[0]


@kernel(inline=True)
def segment_middles(k, ell):
    """P at the segment middles (n, d), P_l + ell_l k_l / 2 (:func:`nodes_and_middles`)."""
    return nodes_and_middles(k, ell, True)[1]


def columns(w: np.ndarray) -> np.ndarray:
    """Rotation vectors as (n, r): r = 1 in the plane (w is (n,)), r = 3 in space."""
    return np.ascontiguousarray(w, dtype=float).reshape(len(w), -1)

