"""The push-out problem (mino)-(const3) linearised at an iterate, and its dual.

The push-out seeks the rotation field omega of least elastic energy (E3)/(E33)/(E35),

    J(omega) = 1/2 sum_l ell_l e^{beta (t - sigma_l)} omega_l . W_l omega_l,
    W_l = c1 k_l k_l^T + c2 (I - k_l k_l^T)      (W = c2 in the plane),

with W at the tangents k_l of P(t_k-), such that the stem turned by omega with
the exact rotation (pig), (k+),

    k_l(omega) = R[Omega_l] k_l,   Omega_l = int_0^{sigma_l} omega  (sigma_l the
    middle of segment l: Omega_l = sum_{m<l} ell_m omega_m + ell_l omega_l / 2),

has every node outside every obstacle: Phi_c(omega) = Phi_i(P_j(omega)) >= 0 for
each constraint c = (node j, obstacle i) within the contact margin (a node in
the concave corner of two overlapping shapes has one for each).

Linearisation at an iterate omega^m (the SQP of :mod:`stemsolver.pushout.sqp`).  The
derivative of the exponential map is d R[Omega] = [J(Omega) dOmega]_x R[Omega],
J the left Jacobian of SO(3), J(phi) = I + a [phi]_x + b [phi]_x^2 with
a = (1 - cos|phi|)/|phi|^2, b = (|phi| - sin|phi|)/|phi|^3 (J = 1 in the plane,
where rotations commute).  So the exact gradient of Phi_c is

    a_{c,l} = ell_l (C_j - D_l) n_c,
    F_l = ell_l J(Omega_l)^T [k_l(omega^m)]_x,  C_j = sum_{l<j} F_l,  D_l = C_l + F_l / 2,

n_c the outer normal at P_j(omega^m).  At omega^m = 0, C_j = [P_j]_x and
D_l = [M_l]_x (M_l the midpoint of segment l), and a_c . omega is the first-order
displacement (disp), (gomdef) of P_j along n_c: ell_l omega_l . ((P_j - M_l) x n_c).
In the plane [v]_x is the row v^perp, so C_j n = P_j x n and D_l n = M_l x n.

The QP of one SQP round is for the *total* omega, with the energy of the whole
omega: min J(omega) s.t. a_c . omega >= b_c := a_c . omega^m - Phi_c(omega^m).
In whitened variables u_l = (ell_l e^{beta(t-s_l)} W_l)^{1/2} omega_l the energy
is |u|^2 / 2 and the rows carry e^{-beta (t - s)/2}, never e^{+beta (t - s)}
(stiff weights stay representable).  It is a least-distance program; its dual is
a non-negative QP in multipliers mu_c >= 0, the point masses of the measure mu_k
on the contact set chi (Lemma 4), and its minimiser is (410):

    omega_l = e^{-beta (t - s_l)} W_l^{-1} sum_{c: j_c > l} mu_c (C_{j_c} - D_l) n_c.

A note on the sign: at omega^m = 0 this is -e^{-beta(t-s)} int n x (P(s') - P(s)) d mu(s'),
the sign of (RC), (nc4) and (410).  The planar equation (2d) prints the obstacle
term with a minus in front of the same positive integrand, which would pull the
stem into the obstacle; the sign used here is the one that pushes out, derived
from the constraint above, and the tests check that it does.

Every product with the rows is a prefix or suffix sum along the stem: the
displacement a . omega of all constraints and the factors of the Gram matrix
G = B B^T of the whitened rows in one pass (:func:`constraint_sums`), O(n + m),
B never formed (in the plane the prefix sums are those of the scalars P_j x n and
M_l x n), G itself in O(m^2) from the factors; omega from mu in O(n + m)
(:func:`rotation`); the constraints sorted by node (the order of the candidate
query and of any subset of it).  In the plane C_j n = P_j x n and D_l n = M_l x n,
so the plane's C and D hold the iterate's nodes P_j and middles M_l themselves,
(n + 1, 1, 2) and (n, 1, 2), and the kernels take the cross product with n where
space takes the product of the row matrices: the plane makes no rows (the
iterate's pass gives P and M).  In space the rows are made segment by segment by
:func:`segment_rows_space` (the left Jacobian), in the pass of
:func:`stemsolver.pushout.sqp.rows`.  The least-distance program is solved on a
working set grown from the violated constraints (:func:`working_set`), each
working set by Lawson-Hanson's reduction of the LDP to a non-negative least
squares problem, solved in the kernel by their active-set method
(:func:`least_distance`).

The metric of the energy is the tuple ``metric = (k, scale, decay, c1, c2, X, S)``
(:func:`energy_metric`): the tangents k of P(t_k-), scale = (ell e^{-beta (t -
sigma)})^{1/2} that whitens the rows, decay = e^{-beta (t - sigma)} and the
weights of (E33); W^{-power} acts through :func:`twist_bend`.  In space X holds
the whitened unit columns scale_l W_l^{-1/2} e_i of each segment and S their
products' prefix sums (:func:`whitened_columns`): they depend on P(t_k-) only,
so the Gram of every round of a push-out reads them instead of making them.
"""
from __future__ import annotations

import math

import numpy as np

from ..compiled.jit import kernel
from ..geometry.vectors import SMALL_TURN
from ..problem.model import Model
from ..problem.stem import Stem

NORMAL = float(np.finfo(float).tiny)  # the least normal number: 1 / decay is finite above it

@kernel(inline=True)
def segment_rows_space(C, D, l, run, k, ell, p0, p1, p2, c, s):
    """C_{l+1} and D_l in space from C_l (``run``: its nine entries, row by row), the tangent k_l and
    Omega_l = (p0, p1, p2), c and s the cosine and sine of |Omega_l| (the rotation (pig) of the same
    segment needs them too):
    F_l = ell_l J(Omega_l)^T [k_l]_x, J the left Jacobian of SO(3), J^T = I - a [phi]_x + b [phi]_x^2,
    a = (1 - c) / |phi|^2 and b = (|phi| - s) / |phi|^3 by their Taylor series below |phi| = SMALL_TURN
    (to |phi|^6, truncation below 1e-17; the quotients lose eps / |phi|^2 to the cancellation in 1 - c).
    Returns C_{l+1} as nine numbers, the caller's running sum (a register, not read back from C)."""
    theta2 = p0 * p0 + p1 * p1 + p2 * p2
    if theta2 < SMALL_TURN ** 2:  # the series, to truncation below 1e-17 (no cancellation in 1 - c, no division)
        a = 0.5 - theta2 * (1 / 24 - theta2 * (1 / 720 - theta2 * (1 / 40320)))
        b = 1 / 6 - theta2 * (1 / 120 - theta2 * (1 / 5040 - theta2 * (1 / 362880)))
    else:
        theta = math.sqrt(theta2)
        a, b = (1 - c) / theta ** 2, (theta - s) / theta ** 3
    # written out in numbers, so the compiled loop keeps them in registers: w = [Omega_l]_x,
    # t = [k_l]_x, j = J^T; the products with the zero diagonals of w and t are left out (exactly
    # what adding them would give: x * 0 adds nothing to a sum of finite numbers)
    w01, w02, w10, w12, w20, w21 = -p2, p1, p2, -p0, -p1, p0
    t01, t02, t10, t12, t20, t21 = -k[l, 2], k[l, 1], k[l, 2], -k[l, 0], -k[l, 1], k[l, 0]
    j00 = 1.0 + b * (w01 * w10 + w02 * w20)
    j01 = 0.0 - a * w01 + b * (w02 * w21)
    j02 = 0.0 - a * w02 + b * (w01 * w12)
    j10 = 0.0 - a * w10 + b * (w12 * w20)
    j11 = 1.0 + b * (w10 * w01 + w12 * w21)
    j12 = 0.0 - a * w12 + b * (w10 * w02)
    j20 = 0.0 - a * w20 + b * (w21 * w10)
    j21 = 0.0 - a * w21 + b * (w20 * w01)
    j22 = 1.0 + b * (w20 * w02 + w21 * w12)
    f00 = ell[l] * (j01 * t10 + j02 * t20)
    f01 = ell[l] * (j00 * t01 + j02 * t21)
    f02 = ell[l] * (j00 * t02 + j01 * t12)
    f10 = ell[l] * (j11 * t10 + j12 * t20)
    f11 = ell[l] * (j10 * t01 + j12 * t21)
    f12 = ell[l] * (j10 * t02 + j11 * t12)
    f20 = ell[l] * (j21 * t10 + j22 * t20)
    f21 = ell[l] * (j20 * t01 + j22 * t21)
    f22 = ell[l] * (j20 * t02 + j21 * t12)
    (r00, r01, r02, r10, r11, r12, r20, r21, r22) = run
    D[l, 0, 0], D[l, 0, 1], D[l, 0, 2] = r00 + f00 / 2, r01 + f01 / 2, r02 + f02 / 2
    D[l, 1, 0], D[l, 1, 1], D[l, 1, 2] = r10 + f10 / 2, r11 + f11 / 2, r12 + f12 / 2
    D[l, 2, 0], D[l, 2, 1], D[l, 2, 2] = r20 + f20 / 2, r21 + f21 / 2, r22 + f22 / 2
    run = (r00 + f00, r01 + f01, r02 + f02, r10 + f10, r11 + f11, r12 + f12, r20 + f20, r21 + f21, r22 + f22)
    C[l + 1, 0, 0], C[l + 1, 0, 1], C[l + 1, 0, 2] = run[0], run[1], run[2]
    C[l + 1, 1, 0], C[l + 1, 1, 1], C[l + 1, 1, 2] = run[3], run[4], run[5]
    C[l + 1, 2, 0], C[l + 1, 2, 1], C[l + 1, 2, 2] = run[6], run[7], run[8]
    return run


@kernel
def twist_bend(x0, x1, x2, k0, k1, k2, w1, w2):
    """W^{-power} x in space (E33): w1 = c1^{-power} on the twist (along the unit tangent k),
    w2 = c2^{-power} on the bend.  Scalars in and out, so the compiled callers inline it."""
    along = x0 * k0 + x1 * k1 + x2 * k2
    return (along * k0 * w1 + (x0 - along * k0) * w2, along * k1 * w1 + (x1 - along * k1) * w2,
            along * k2 * w1 + (x2 - along * k2) * w2)


@kernel
def node_shift(C, node):
    """The mean of C over the constraint nodes (in the plane the mean node): C_j - D_l does not
    change when both are shifted by it, and the prefix sums are then taken on small numbers."""
    r, dd = C.shape[1:]
    shift = np.zeros((r, dd))
    for c in range(len(node)):
        for q in range(r):
            for e in range(dd):
                shift[q, e] += C[node[c], q, e]
    if len(node):
        shift /= len(node)
    return shift


@kernel
def levers(C, shift, node, normal):
    """(C_j - shift) n_c per constraint, (m, r); in the plane (P_j - shift) x n_c."""
    r, dd = C.shape[1:]
    out = np.zeros((len(node), r))
    if r == 1:
        for c in range(len(node)):
            j = node[c]
            out[c, 0] = (C[j, 0, 0] - shift[0, 0]) * normal[c, 1] - (C[j, 0, 1] - shift[0, 1]) * normal[c, 0]
        return out
    for c in range(len(node)):
        for q in range(r):
            for e in range(dd):
                out[c, q] += (C[node[c], q, e] - shift[q, e]) * normal[c, e]
    return out


@kernel
def constraint_sums(C, D, metric, ell, omega, node, normal):
    """The prefix sums of a round for every constraint (``node`` sorted), in one pass over the
    segments up to the last node: the displacement a_c . omega (the first-order move (disp),
    (gomdef) of node j_c along n_c at omega^m = 0) and the factors y, z (m, p) of the Gram matrix
    G = B B^T of the whitened rows, B never formed: G_cd = y_c . z_d for c <= d (:func:`gram_entry`).

    a_c . omega = sum_{l < j_c} ell_l omega_l . (C_j - D_l) n_c: the prefix sums of ell omega and
    of ell D^T omega.  (C_j - D_l) n_c = [I, -D_l] z_c with z_c = (C_j n_c, n_c), so with
    K_l = scale_l W_l^{-1/2} [I, -D_l] (r x p, p = r + d),  G_cd = z_c . Q_{min(j_c, j_d)} z_d,
    Q_j = sum_{l<j} K_l^T K_l, and y_c = Q_{j_c} z_c.  In the plane K_l is the row
    scale_l c2^{-1/2} (1, -(M_l x . - shift)): with the three sums of the displacement, nine running
    sums; in space the six of the displacement and the 21 of the 3 x 6 blocks K_l, of which the six
    of the unit columns x, y, z are the metric's prefix sums S.  The sums are numbers (the compiled
    loop keeps them in registers), taken on C and D less their mean over the constraint nodes
    (:func:`node_shift`: C_j - D_l does not change, and the sums are of small numbers)."""
    k, scale, _, c1, c2, X, S = metric
    m, (r, dd) = len(node), C.shape[1:]
    p = r + dd
    w1, w2 = c1 ** -0.5, c2 ** -0.5
    shift = node_shift(C, node)
    lever = levers(C, shift, node, normal)
    moved = np.empty(m)
    z = np.empty((m, p))
    for c in range(m):
        for q in range(r):
            z[c, q] = lever[c, q]
        for e in range(dd):
            z[c, r + e] = normal[c, e]
    y = np.empty((m, p))  # y_c = Q_{j_c} z_c, Q symmetric: the sums a_ef (e <= f) are its upper triangle
    o0 = o1 = o2 = e0 = e1 = e2 = 0.0  # the displacement's sums of ell omega (o) and of ell D^T omega (e)
    a00 = a01 = a02 = a03 = a04 = a05 = a11 = a12 = a13 = a14 = a15 = a22 = a23 = a24 = a25 = 0.0
    a33 = a34 = a35 = a44 = a45 = a55 = 0.0
    l = 0
    for c in range(m):
        if r == 1:  # in the plane
            while l < node[c]:
                turn = omega[l, 0] * ell[l]
                o0 += turn
                mx, my = D[l, 0, 0] - shift[0, 0], D[l, 0, 1] - shift[0, 1]  # M_l less the mean node
                e0 -= my * turn  # the row D_l = M_l^perp = (-my, mx)
                e1 += mx * turn
                s = scale[l] * w2
                k1, k2 = s * my, -s * mx
                a00 += s * s
                a01 += s * k1
                a02 += s * k2
                a11 += k1 * k1
                a12 += k1 * k2
                a22 += k2 * k2
                l += 1
            moved[c] = o0 * lever[c, 0] - e0 * normal[c, 0] - e1 * normal[c, 1]
            z0, z1, z2 = z[c, 0], z[c, 1], z[c, 2]
            y[c, 0] = a00 * z0 + a01 * z1 + a02 * z2
            y[c, 1] = a01 * z0 + a11 * z1 + a12 * z2
            y[c, 2] = a02 * z0 + a12 * z1 + a22 * z2
        if r == 3:  # in space
            while l < node[c]:
                h0, h1, h2 = omega[l, 0] * ell[l], omega[l, 1] * ell[l], omega[l, 2] * ell[l]  # the turn ell omega
                o0, o1, o2 = o0 + h0, o1 + h1, o2 + h2
                e0 += 0.0 + (D[l, 0, 0] - shift[0, 0]) * h0 + (D[l, 1, 0] - shift[1, 0]) * h1 + (D[l, 2, 0] - shift[2, 0]) * h2
                e1 += 0.0 + (D[l, 0, 1] - shift[0, 1]) * h0 + (D[l, 1, 1] - shift[1, 1]) * h1 + (D[l, 2, 1] - shift[2, 1]) * h2
                e2 += 0.0 + (D[l, 0, 2] - shift[0, 2]) * h0 + (D[l, 1, 2] - shift[1, 2]) * h1 + (D[l, 2, 2] - shift[2, 2]) * h2
                s, k0, k1, k2 = scale[l], k[l, 0], k[l, 1], k[l, 2]
                x0, x1, x2, y0, y1, y2 = X[l, 0], X[l, 1], X[l, 2], X[l, 3], X[l, 4], X[l, 5]
                z0, z1, z2 = X[l, 6], X[l, 7], X[l, 8]
                u0, u1, u2 = twist_bend(s * -(D[l, 0, 0] - shift[0, 0]), s * -(D[l, 1, 0] - shift[1, 0]),
                                         s * -(D[l, 2, 0] - shift[2, 0]), k0, k1, k2, w1, w2)
                v0, v1, v2 = twist_bend(s * -(D[l, 0, 1] - shift[0, 1]), s * -(D[l, 1, 1] - shift[1, 1]),
                                         s * -(D[l, 2, 1] - shift[2, 1]), k0, k1, k2, w1, w2)
                t0, t1, t2 = twist_bend(s * -(D[l, 0, 2] - shift[0, 2]), s * -(D[l, 1, 2] - shift[1, 2]),
                                         s * -(D[l, 2, 2] - shift[2, 2]), k0, k1, k2, w1, w2)
                a03 += x0 * u0 + x1 * u1 + x2 * u2
                a04 += x0 * v0 + x1 * v1 + x2 * v2
                a05 += x0 * t0 + x1 * t1 + x2 * t2
                a13 += y0 * u0 + y1 * u1 + y2 * u2
                a14 += y0 * v0 + y1 * v1 + y2 * v2
                a15 += y0 * t0 + y1 * t1 + y2 * t2
                a23 += z0 * u0 + z1 * u1 + z2 * u2
                a24 += z0 * v0 + z1 * v1 + z2 * v2
                a25 += z0 * t0 + z1 * t1 + z2 * t2
                a33 += u0 * u0 + u1 * u1 + u2 * u2
                a34 += u0 * v0 + u1 * v1 + u2 * v2
                a35 += u0 * t0 + u1 * t1 + u2 * t2
                a44 += v0 * v0 + v1 * v1 + v2 * v2
                a45 += v0 * t0 + v1 * t1 + v2 * t2
                a55 += t0 * t0 + t1 * t1 + t2 * t2
                l += 1
            moved[c] = (0.0 + o0 * lever[c, 0] + o1 * lever[c, 1] + o2 * lever[c, 2]
                        - e0 * normal[c, 0] - e1 * normal[c, 1] - e2 * normal[c, 2])
            a00, a01, a02, a11, a12, a22 = S[l, 0], S[l, 1], S[l, 2], S[l, 3], S[l, 4], S[l, 5]
            z0, z1, z2, z3, z4, z5 = z[c, 0], z[c, 1], z[c, 2], z[c, 3], z[c, 4], z[c, 5]
            y[c, 0] = a00 * z0 + a01 * z1 + a02 * z2 + a03 * z3 + a04 * z4 + a05 * z5
            y[c, 1] = a01 * z0 + a11 * z1 + a12 * z2 + a13 * z3 + a14 * z4 + a15 * z5
            y[c, 2] = a02 * z0 + a12 * z1 + a22 * z2 + a23 * z3 + a24 * z4 + a25 * z5
            y[c, 3] = a03 * z0 + a13 * z1 + a23 * z2 + a33 * z3 + a34 * z4 + a35 * z5
            y[c, 4] = a04 * z0 + a14 * z1 + a24 * z2 + a34 * z3 + a44 * z4 + a45 * z5
            y[c, 5] = a05 * z0 + a15 * z1 + a25 * z2 + a35 * z3 + a45 * z4 + a55 * z5
    return moved, y, z


@kernel(inline=True)
def gram_entry(y, z, c, d):
    """G_cd from the factors of :func:`constraint_sums`: y_c . z_d with c <= d (j_c <= j_d), summed in order."""
    if c > d:
        c, d = d, c
    total = 0.0
    for e in range(y.shape[1]):
        total += y[c, e] * z[d, e]
    return total


@kernel
def gram_block(y, z, rows, cols):
    """G[rows][:, cols] from the factors of :func:`constraint_sums` (O(len(rows) len(cols) p))."""
    G = np.empty((len(rows), len(cols)))
    for a in range(len(rows)):
        for b in range(len(cols)):
            G[a, b] = gram_entry(y, z, rows[a], cols[b])
    return G


@kernel
def rotation(C, D, metric, mu, node, normal):
    """Formula (410): omega (n, r) from the multipliers mu_c, by suffix sums of mu C n and mu n
    over the constraints at nodes j > l (``node`` sorted); O(n + m).  The sums are numbers, three
    in the plane and six in space (not arrays: the compiled loop keeps them in registers)."""
    k, _, decay, c1, c2, _, _ = metric
    n, m, (r, dd) = len(decay), len(node), C.shape[1:]
    w1, w2 = 1 / c1, 1 / c2
    shift = node_shift(C, node)
    lever = levers(C, shift, node, normal)
    omega = np.empty((n, r))
    at = 0
    if r == 1:
        s1 = s20 = s21 = 0.0
        for l in range(n - 1, -1, -1):
            while at < m and node[m - 1 - at] > l:
                c = m - 1 - at
                s1 += mu[c] * lever[c, 0]
                s20 += mu[c] * normal[c, 0]
                s21 += mu[c] * normal[c, 1]
                at += 1
            total = (D[l, 0, 0] - shift[0, 0]) * s21 - (D[l, 0, 1] - shift[0, 1]) * s20  # (M_l - shift) x sum mu n
            omega[l, 0] = (s1 - total) * decay[l] * w2
        return omega
    a0 = a1 = a2 = b0 = b1 = b2 = 0.0  # in space: the sums of mu C n and of mu n
    for l in range(n - 1, -1, -1):
        while at < m and node[m - 1 - at] > l:
            c = m - 1 - at
            a0, a1, a2 = a0 + mu[c] * lever[c, 0], a1 + mu[c] * lever[c, 1], a2 + mu[c] * lever[c, 2]
            b0, b1, b2 = b0 + mu[c] * normal[c, 0], b1 + mu[c] * normal[c, 1], b2 + mu[c] * normal[c, 2]
            at += 1
        x0 = (a0 - (0.0 + (D[l, 0, 0] - shift[0, 0]) * b0 + (D[l, 0, 1] - shift[0, 1]) * b1
                    + (D[l, 0, 2] - shift[0, 2]) * b2)) * decay[l]
        x1 = (a1 - (0.0 + (D[l, 1, 0] - shift[1, 0]) * b0 + (D[l, 1, 1] - shift[1, 1]) * b1
                    + (D[l, 1, 2] - shift[1, 2]) * b2)) * decay[l]
        x2 = (a2 - (0.0 + (D[l, 2, 0] - shift[2, 0]) * b0 + (D[l, 2, 1] - shift[2, 1]) * b1
                    + (D[l, 2, 2] - shift[2, 2]) * b2)) * decay[l]
        omega[l, 0], omega[l, 1], omega[l, 2] = twist_bend(x0, x1, x2, k[l, 0], k[l, 1], k[l, 2], w1, w2)
    return omega


@kernel
def energy(omega, metric, lengths, age, beta):
    """J(omega) of (E3)/(E33), the weight e^{+beta (t - s)} applied only to omega (stiff weights stay
    representable): as 1 / decay of the metric where decay is a normal number, as e^{beta age} where
    it underflows."""
    k, _, decay, c1, c2, _, _ = metric
    w1, w2 = math.sqrt(c1), math.sqrt(c2)
    total = 0.0
    for l in range(len(lengths)):
        if omega.shape[1] == 1:
            square = (omega[l, 0] * w2) ** 2
        else:
            x0, x1, x2 = twist_bend(omega[l, 0], omega[l, 1], omega[l, 2], k[l, 0], k[l, 1], k[l, 2], w1, w2)
            square = x0 ** 2 + x1 ** 2 + x2 ** 2
        if decay[l] >= NORMAL:
            total += lengths[l] * square / decay[l]
        else:
            total += lengths[l] * math.exp(beta * age[l]) * square
    return 0.5 * total


@kernel
def whitened_columns(k, scale, c1, c2):
    """In space, X (n, 9): the columns x, y, z = scale_l W_l^{-1/2} e_1, e_2, e_3 of each segment, and
    S (n + 1, 6): the prefix sums sum_{l<j} of x.x, x.y, x.z, y.y, y.z, z.z (:func:`constraint_sums`);
    empty in the plane."""
    n, d = k.shape
    if d == 2:
        return np.empty((0, 9)), np.empty((0, 6))
    w1, w2 = c1 ** -0.5, c2 ** -0.5
    X, S = np.empty((n, 9)), np.empty((n + 1, 6))
    a00 = a01 = a02 = a11 = a12 = a22 = 0.0
    for l in range(n):
        s, k0, k1, k2 = scale[l], k[l, 0], k[l, 1], k[l, 2]
        S[l, 0], S[l, 1], S[l, 2], S[l, 3], S[l, 4], S[l, 5] = a00, a01, a02, a11, a12, a22
        x0, x1, x2 = twist_bend(s, 0.0, 0.0, k0, k1, k2, w1, w2)
        y0, y1, y2 = twist_bend(0.0, s, 0.0, k0, k1, k2, w1, w2)
        z0, z1, z2 = twist_bend(0.0, 0.0, s, k0, k1, k2, w1, w2)
        X[l, 0], X[l, 1], X[l, 2], X[l, 3], X[l, 4], X[l, 5] = x0, x1, x2, y0, y1, y2
        X[l, 6], X[l, 7], X[l, 8] = z0, z1, z2
        a00 += x0 * x0 + x1 * x1 + x2 * x2
        a01 += x0 * y0 + x1 * y1 + x2 * y2
        a02 += x0 * z0 + x1 * z1 + x2 * z2
        a11 += y0 * y0 + y1 * y1 + y2 * y2
        a12 += y0 * z0 + y1 * z1 + y2 * z2
        a22 += z0 * z0 + z1 * z1 + z2 * z2
    S[n, 0], S[n, 1], S[n, 2], S[n, 3], S[n, 4], S[n, 5] = a00, a01, a02, a11, a12, a22
    return X, S


@kernel(inline=True)
def metric_of(k, ell, decay, c1, c2):
    """The metric of the energy (E3)/(E33)/(E35) at the tangents k of P(t_k-), segment lengths
    ell and decay = e^{-beta (t - sigma)}: (k, scale, decay, c1, c2, X, S), scale = (ell
    decay)^{1/2}, X and S the whitened columns and their sums in space (:func:`whitened_columns`).
    The callers compute decay with numpy's exp, whose last bit differs from the C library's
    (a kernel's) on some arguments: the push-out's numbers stay those of numpy's exp."""
    scale = np.empty(len(ell))
    for l in range(len(ell)):
        scale[l] = math.sqrt(ell[l] * decay[l])
    X, S = whitened_columns(k, scale, c1, c2)
    return k, scale, decay, c1, c2, X, S


def energy_metric(stem: Stem, lengths: np.ndarray, model: Model) -> tuple:
    """The metric of the energy (E3)/(E33)/(E35) at P(t_k-) with segment lengths ``lengths``
    (:func:`metric_of`)."""
    return metric_of(np.ascontiguousarray(stem.k, dtype=float), np.ascontiguousarray(lengths, dtype=float),
                     stem.decay(float(model.beta)), float(model.c1), float(model.c2))


INFEASIBLE = 1e10  # |u|^2 of a program over that of its most demanding constraint alone: infeasible


@kernel(inline=True)
def factor_append(L, order, p, A, j):
    """Append the column j of A to the passive set of the factor: L[:p, :p] is the Cholesky factor of
    A[order[:p], order[:p]], the passive columns in the order they entered; its row p becomes that of
    j (O(p^2)).  False, and the passive set unchanged, when the column depends on the passive ones to
    rounding (its pivot is at most 1e-13 A_jj)."""
    for i in range(p):
        total = A[j, order[i]]
        for q in range(i):
            total -= L[p, q] * L[i, q]
        L[p, i] = total / L[i, i]
    total = A[j, j]
    for q in range(p):
        total -= L[p, q] * L[p, q]
    if total <= 1e-13 * A[j, j]:
        return False
    L[p, p] = math.sqrt(total)
    order[p] = j
    return True


@kernel(inline=True)
def factor_drop(L, order, p, q):
    """Remove the passive column at position q of the factor of :func:`factor_append` (O(p^2)): the
    rows below q keep their part left of q, and the block right of it, whose product loses the
    removed column's share x x^T, is the factor of the same product plus x x^T (a rank-one update by
    rotations); then the rows and columns after q move up by one."""
    for k in range(q + 1, p):
        r = math.hypot(L[k, k], L[k, q])
        c, s = r / L[k, k], L[k, q] / L[k, k]
        L[k, k] = r
        for i in range(k + 1, p):
            L[i, k] = (L[i, k] + s * L[i, q]) / c
            L[i, q] = c * L[i, q] - s * L[i, k]
    for i in range(q, p - 1):
        order[i] = order[i + 1]
        for e in range(q):
            L[i, e] = L[i + 1, e]
        for e in range(q, i + 1):
            L[i, e] = L[i + 1, e + 1]


@kernel(inline=True)
def factor_solve(L, order, p, h, z):
    """z with A_PP z_P = h_P on the passive set of the factor, z = 0 off it (``z`` is overwritten):
    two triangular solves, O(p^2)."""
    z[:] = 0.0
    y = np.empty(p)
    for i in range(p):
        total = h[order[i]]
        for q in range(i):
            total -= L[i, q] * y[q]
        y[i] = total / L[i, i]
    for i in range(p - 1, -1, -1):
        total = y[i]
        for q in range(i + 1, p):
            total -= L[q, i] * z[order[q]]
        z[order[i]] = total / L[i, i]


@kernel(inline=True)
def passive_start(L, order, A, h, start, passive, z):
    """A first passive set of Lawson-Hanson's method from the flagged columns ``start``: each enters
    the factor (:func:`factor_append`; one dependent on those before does not), then every column
    whose least squares value z is not positive leaves, until all are; returns p, with ``passive``
    and z (the least squares on the passive set, 0 off it) set.  Any such set is a state of the
    method (w = z > 0 on the passive set), from which its steps reach the same minimum."""
    p = 0
    for j in range(len(h)):
        if start[j] and factor_append(L, order, p, A, j):
            passive[j], p = True, p + 1
    while True:
        factor_solve(L, order, p, h, z)
        kept = p
        for i in range(p - 1, -1, -1):
            if z[order[i]] <= 0:
                passive[order[i]] = False
                factor_drop(L, order, kept, i)
                kept -= 1
        if kept == p:
            break
        p = kept
    return p


@kernel
def least_distance(G, h, start=None):
    """Multipliers mu >= 0 of  min |u|^2/2  s.t.  B u >= h, given G = B B^T; ok False if the
    constraints are infeasible.  ``start`` (a flag per constraint, or None): the passive set to
    start from (:func:`passive_start`).

    Lawson-Hanson's LDP reduction: with E = [B^T; h^T] and f = e_{last}, the NNLS
    min |E w - f| over w >= 0 gives mu = w / (1 - h . w), and the program is
    infeasible when 1 - h . w vanishes.  E^T E = G + h h^T and E^T f = h, so the
    NNLS is solved by Lawson-Hanson's active-set method on these normal equations
    (B never formed): the column of largest gradient h - (G + h h^T) w enters the
    passive set, the least squares on the passive set by its Cholesky factor, and a
    passive variable that would turn negative leaves it.  The factor is updated, not
    made again: a column that enters appends a row (:func:`factor_append`), one that
    leaves is removed by a rank-one update (:func:`factor_drop`), so a step costs
    O(m p) (the gradient) and a program with p active constraints O(m p^2), where a
    factor made anew at every step cost O(p^4).  A column dependent on the passive
    ones to rounding (a duplicated or collinear row) never enters, nor does a null
    one (a row that vanishes with h_c = 0, the constraint 0 >= 0).  From a ``start``
    near the solution (the active set of the last program of the push-out), the
    steps are the few columns that differ.  The program is
    infeasible to rounding when its |u|^2 ~ 1 / (1 - h . w) exceeds INFEASIBLE times
    that of its most demanding constraint alone (rows that cancel: a straight stem
    whose tip is in the concave corner of two shapes with normals on either side
    of it), or 1e12.
    """
    m = len(h)
    A = np.empty((m, m))
    size = np.empty(m)
    for i in range(m):
        for j in range(m):
            A[i, j] = G[i, j] + h[i] * h[j]
        size[i] = math.sqrt(max(A[i, i], 0.0))
    w, z = np.zeros(m), np.zeros(m)
    passive = np.zeros(m, dtype=np.bool_)
    barred = np.zeros(m, dtype=np.bool_)
    L, order, p = np.empty((m, m)), np.empty(m, dtype=np.int64), 0  # the factor of the passive set
    if start is not None:
        p = passive_start(L, order, A, h, start, passive, z)
        for j in range(m):
            w[j] = z[j]
    tol = 10 * max(m, 1) * 2.2e-16
    for _ in range(3 * m + 10):
        carried = np.flatnonzero(w)  # the gradient h - A w of a column, over the w that are not 0
        enter, best = -1, 0.0
        for j in range(m):
            if passive[j] or barred[j]:
                continue
            gradient = h[j]
            for i in carried:
                gradient -= A[j, i] * w[i]
            if size[j] > 0 and gradient > tol * size[j] and gradient / size[j] > best:
                enter, best = j, gradient / size[j]
        if enter < 0:
            break
        if not factor_append(L, order, p, A, enter):  # the entering column depends on the passive ones
            barred[enter], w[enter] = True, 0.0
            continue
        passive[enter], p = True, p + 1
        while True:
            factor_solve(L, order, p, h, z)
            alpha, leave = np.inf, -1  # the longest step towards z that keeps w >= 0
            for j in range(m):
                if passive[j] and z[j] <= 0:
                    step = w[j] / (w[j] - z[j]) if w[j] > z[j] else 0.0
                    if step < alpha:
                        alpha, leave = step, j
            if leave < 0:
                for j in range(m):
                    w[j] = z[j]
                barred[:] = False
                break
            w += alpha * (z - w)
            w[leave] = 0.0
            for i in range(p - 1, -1, -1):
                if w[order[i]] <= 0:
                    passive[order[i]] = False
                    factor_drop(L, order, p, i)
                    p -= 1
            if not passive[enter]:  # the entering column left at once: rounding, not progress
                barred[enter] = True
                break
    denom = 1.0 - h @ w  # = |E w - f|^2 at the NNLS solution, and 1 / denom ~ |u|^2
    alone = 0.0  # the largest |u|^2 of one violated constraint on its own, h_c^2 / G_cc
    for c in range(m):
        if h[c] > 0:
            alone = max(alone, h[c] ** 2 / G[c, c] if G[c, c] > 0 else np.inf)
    if denom <= 1e-12 or (1 - denom) > INFEASIBLE * alone * denom:
        return w, False
    return w / denom, True


@kernel(inline=True)
def working_set(C, D, metric, node, normal, b, y, z, warm, phi):
    """The QP  min J(omega)  s.t.  a_c . omega >= b_c  on all constraints, solved on a working set.

    Starting from the warm start ``warm`` (a flag per constraint: active before) and the
    constraints that the iterate the rows are taken at violates (``phi``: Phi_c there, < 0; at
    omega^m = 0, where b = -Phi, those that omega = 0 violates, b_c > 0; a warm iterate holds
    out many constraints that omega = 0 would violate, few of them active), solve the LDP on the
    working set, add every constraint its solution violates, and repeat; each LDP
    starts from the active set before it (``warm``, then the last solution's).  The
    result satisfies every constraint with mu = 0 off the working set, so it is
    the QP's solution on all of them (KKT), at the cost of the few rows that matter.

    y, z: the factors of the Gram matrix of all the constraints (:func:`constraint_sums`, the pass
    over the segments that also gives b), so every working set's Gram matrix and the displacement
    a . omega = G mu of its solution at every constraint are sums over the working set,
    O(m |work| p), and omega of mu by (410) is made once, for the last working set (:func:`rotation`).
    Returns the working set, its Gram matrix, mu on all constraints, omega of mu and whether the
    working set is feasible (if not, the rows vanish or cancel: (B); omega is then that of the
    last feasible working set).
    """
    chosen = np.empty(len(b), dtype=np.bool_)
    for c in range(len(b)):
        chosen[c] = warm[c] or phi[c] < 0
    work = np.flatnonzero(chosen)
    mu = np.zeros(len(b))
    G = np.zeros((0, 0))
    solved = np.zeros(0, dtype=np.int64)  # the working set whose solution mu holds
    active = warm.copy()  # where the least-distance program starts: the pairs active before
    feasible = True
    while True:
        mu_work = np.zeros(0)  # the solution of an empty working set: omega = 0
        if len(work):
            G = gram_block(y, z, work, work)
            mu_work, feasible = least_distance(G, b[work], active[work])
            if not feasible:
                break
        mu[:] = 0.0
        for c in range(len(work)):
            mu[work[c]] = mu_work[c]
        solved = work
        violated = False
        for c in range(len(b)):
            active[c] = mu[c] > 0
            if not chosen[c]:
                moved = 0.0  # a_c . omega of the solution: (G mu)_c
                for e in range(len(work)):
                    moved += gram_entry(y, z, c, work[e]) * mu_work[e]
                if moved < b[c]:
                    chosen[c] = violated = True
        if not violated:
            break
        work = np.flatnonzero(chosen)
    omega = rotation(C, D, metric, mu[solved], node[solved], normal[solved])
    return work, G, mu, omega, feasible
