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

Linearisation at an iterate omega^m (the SQP of :mod:`stemsolver.pushout`).  The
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

Every product with the rows is a prefix or suffix sum along the stem, one
compiled kernel each: the Gram matrix G = B B^T of the whitened rows in
O(n + m^2), B never formed; the displacement a . omega of all constraints and
omega from mu in O(n + m).  The rows C, D are built by one kernel in the plane
and one in space (the left Jacobian), so a planar run compiles no 3D code.  The
least-distance program is solved by scipy's NNLS (Lawson-Hanson's LDP
reduction) on a working set grown from the violated constraints.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.optimize import nnls

from .geometry import columns, midpoint_sums
from .jit import kernel
from .model import Model
from .stem import Stem


@kernel
def rows_plane(k, ell):
    """C (n+1, 1, 2) and D (n, 1, 2) in the plane: F_l = ell_l k_l^perp, C_j = sum_{l<j} F_l,
    D_l = C_l + F_l / 2."""
    n = k.shape[0]
    C = np.zeros((n + 1, 1, 2))
    D = np.empty((n, 1, 2))
    for l in range(n):
        f0, f1 = ell[l] * -k[l, 1], ell[l] * k[l, 0]
        C[l + 1, 0, 0], C[l + 1, 0, 1] = C[l, 0, 0] + f0, C[l, 0, 1] + f1
        D[l, 0, 0], D[l, 0, 1] = C[l, 0, 0] + f0 / 2, C[l, 0, 1] + f1 / 2
    return C, D


@kernel
def rows_space(k, ell, Omega):
    """C (n+1, 3, 3) and D (n, 3, 3) in space: F_l = ell_l J(Omega_l)^T [k_l]_x, J the left
    Jacobian of SO(3), J^T = I - a [phi]_x + b [phi]_x^2 (Taylor series below |phi| = 1e-4)."""
    n = k.shape[0]
    C = np.zeros((n + 1, 3, 3))
    D = np.empty((n, 3, 3))
    S, K, JT = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
    for l in range(n):
        p0, p1, p2 = Omega[l, 0], Omega[l, 1], Omega[l, 2]
        theta2 = p0 * p0 + p1 * p1 + p2 * p2
        if math.sqrt(theta2) < 1e-4:
            a, b = 0.5 - theta2 / 24, 1 / 6 - theta2 / 120
        else:
            theta = math.sqrt(theta2)
            a, b = (1 - math.cos(theta)) / theta ** 2, (theta - math.sin(theta)) / theta ** 3
        S[0, 0], S[0, 1], S[0, 2] = 0.0, -p2, p1
        S[1, 0], S[1, 1], S[1, 2] = p2, 0.0, -p0
        S[2, 0], S[2, 1], S[2, 2] = -p1, p0, 0.0
        K[0, 0], K[0, 1], K[0, 2] = 0.0, -k[l, 2], k[l, 1]
        K[1, 0], K[1, 1], K[1, 2] = k[l, 2], 0.0, -k[l, 0]
        K[2, 0], K[2, 1], K[2, 2] = -k[l, 1], k[l, 0], 0.0
        for p in range(3):
            for q in range(3):
                square = S[p, 0] * S[0, q] + S[p, 1] * S[1, q] + S[p, 2] * S[2, q]
                JT[p, q] = (1.0 if p == q else 0.0) - a * S[p, q] + b * square
        for p in range(3):
            for q in range(3):
                f = ell[l] * (JT[p, 0] * K[0, q] + JT[p, 1] * K[1, q] + JT[p, 2] * K[2, q])
                C[l + 1, p, q] = C[l, p, q] + f
                D[l, p, q] = C[l, p, q] + f / 2
    return C, D


@kernel
def twist_bend(x0, x1, x2, k0, k1, k2, w1, w2):
    """W^{-power} x in space (E33): w1 = c1^{-power} on the twist (along the unit tangent k),
    w2 = c2^{-power} on the bend.  Scalars in and out, so the compiled callers inline it."""
    along = x0 * k0 + x1 * k1 + x2 * k2
    return (along * k0 * w1 + (x0 - along * k0) * w2, along * k1 * w1 + (x1 - along * k1) * w2,
            along * k2 * w1 + (x2 - along * k2) * w2)


@kernel
def node_shift(C, node):
    """The mean of C over the constraint nodes: C_j - D_l does not change when both are shifted
    by it, and the prefix sums are then taken on small numbers."""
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
    """(C_j - shift) n_c per constraint, (m, r)."""
    r, dd = C.shape[1:]
    out = np.zeros((len(node), r))
    for c in range(len(node)):
        for q in range(r):
            for e in range(dd):
                out[c, q] += (C[node[c], q, e] - shift[q, e]) * normal[c, e]
    return out


@kernel
def gram_kernel(C, D, k, scale, w1, w2, node, normal):
    """G = B B^T of the whitened rows, see :meth:`Linearisation.gram`."""
    m, (r, dd) = len(node), C.shape[1:]
    p = r + dd
    shift = node_shift(C, node)
    lever = levers(C, shift, node, normal)
    z = np.empty((m, p))
    for c in range(m):
        for q in range(r):
            z[c, q] = lever[c, q]
        for e in range(dd):
            z[c, r + e] = normal[c, e]
    Q = np.zeros((m, p, p))
    acc = np.zeros((p, p))
    Kt = np.zeros((p, r))  # K_l^T: row e is column e of K_l
    l = 0
    for c in np.argsort(node):
        while l < node[c]:
            for e in range(p):
                for q in range(r):
                    unit = (1.0 if e == q else 0.0) if e < r else -(D[l, q, e - r] - shift[q, e - r])
                    Kt[e, q] = scale[l] * unit
                if r == 1:
                    Kt[e, 0] *= w2
                else:
                    Kt[e, 0], Kt[e, 1], Kt[e, 2] = twist_bend(Kt[e, 0], Kt[e, 1], Kt[e, 2],
                                                              k[l, 0], k[l, 1], k[l, 2], w1, w2)
            for e in range(p):
                for f in range(p):
                    total = 0.0
                    for q in range(r):
                        total += Kt[e, q] * Kt[f, q]
                    acc[e, f] += total
            l += 1
        for e in range(p):
            for f in range(p):
                Q[c, e, f] = acc[e, f]
    G = np.empty((m, m))
    for c in range(m):
        for d in range(m):
            near = c if node[c] <= node[d] else d
            total = 0.0
            for e in range(p):
                inner = 0.0
                for f in range(p):
                    inner += Q[near, e, f] * z[d, f]
                total += z[c, e] * inner
            G[c, d] = total
    return G


@kernel
def displacement_kernel(C, D, ell, omega, node, normal):
    """a_c . omega of every constraint, see :meth:`Linearisation.displacement`."""
    n, (r, dd) = len(ell), C.shape[1:]
    shift = node_shift(C, node)
    lever = levers(C, shift, node, normal)
    s1 = np.zeros((n + 1, r))
    s2 = np.zeros((n + 1, dd))
    for l in range(n):
        for q in range(r):
            s1[l + 1, q] = s1[l, q] + omega[l, q] * ell[l]
        for e in range(dd):
            total = 0.0
            for q in range(r):
                total += (D[l, q, e] - shift[q, e]) * (omega[l, q] * ell[l])
            s2[l + 1, e] = s2[l, e] + total
    out = np.empty(len(node))
    for c in range(len(node)):
        j, total = node[c], 0.0
        for q in range(r):
            total += s1[j, q] * lever[c, q]
        for e in range(dd):
            total -= s2[j, e] * normal[c, e]
        out[c] = total
    return out


@kernel
def rotation_kernel(C, D, k, decay, w1, w2, mu, node, normal):
    """omega from mu by (410), see :meth:`Linearisation.rotation`; (n, r)."""
    n, (r, dd) = len(decay), C.shape[1:]
    shift = node_shift(C, node)
    lever = levers(C, shift, node, normal)
    t1 = np.zeros((n + 1, r))
    t2 = np.zeros((n + 1, dd))
    for c in range(len(node)):
        for q in range(r):
            t1[node[c], q] += mu[c] * lever[c, q]
        for e in range(dd):
            t2[node[c], e] += mu[c] * normal[c, e]
    omega = np.empty((n, r))
    s1, s2 = np.zeros(r), np.zeros(dd)
    for l in range(n - 1, -1, -1):  # sums over the constraints at nodes j > l
        for q in range(r):
            s1[q] += t1[l + 1, q]
        for e in range(dd):
            s2[e] += t2[l + 1, e]
        for q in range(r):
            total = 0.0
            for e in range(dd):
                total += (D[l, q, e] - shift[q, e]) * s2[e]
            omega[l, q] = (s1[q] - total) * decay[l]
        if r == 1:
            omega[l, 0] *= w2
        else:
            omega[l, 0], omega[l, 1], omega[l, 2] = twist_bend(omega[l, 0], omega[l, 1], omega[l, 2],
                                                               k[l, 0], k[l, 1], k[l, 2], w1, w2)
    return omega


@kernel
def energy_kernel(omega, k, lengths, age, beta, w1, w2):
    """J(omega) of (E3)/(E33) with w = c^{1/2}: e^{+beta (t - s)} only on omega."""
    total = 0.0
    for l in range(len(lengths)):
        if omega.shape[1] == 1:
            square = (omega[l, 0] * w2) ** 2
        else:
            x0, x1, x2 = twist_bend(omega[l, 0], omega[l, 1], omega[l, 2], k[l, 0], k[l, 1], k[l, 2], w1, w2)
            square = x0 ** 2 + x1 ** 2 + x2 ** 2
        total += lengths[l] * math.exp(beta * age[l]) * square
    return 0.5 * total


def cumulative_rotation(omega: np.ndarray, lengths: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Omega = int_0^s omega at each segment's middle, and over the whole grown part (pig);
    in the shape of omega ((n,) in the plane)."""
    inner, total = midpoint_sums(columns(omega), lengths)
    return (inner[:, 0], total[0]) if omega.ndim == 1 else (inner, total)


class Energy:
    """The deformation energy (E3)/(E33)/(E35) of the push-out at P(t_k-), and its metric.

    ``scale`` = (ell e^{-beta (t - sigma)})^{1/2} whitens the rows; ``decay`` =
    e^{-beta (t - sigma)}; W^{-power} acts through :func:`twist_bend` with the
    weights ``weights(power)`` = (c1^{-power}, c2^{-power}).
    """

    def __init__(self, stem: Stem, model: Model):
        self.dim, self.k = stem.dim, stem.k
        self.c1, self.c2, self.beta = model.c1, model.c2, model.beta
        self.lengths, self.age = stem.lengths, stem.age
        self.decay = np.exp(-model.beta * self.age)
        self.scale = np.sqrt(self.lengths * self.decay)

    def weights(self, power: float) -> tuple[float, float]:
        return float(self.c1 ** -power), float(self.c2 ** -power)

    def __call__(self, omega: np.ndarray) -> float:
        """J(omega) of (E3)/(E33), computed with e^{+beta (t - s)} only on omega."""
        return float(energy_kernel(columns(omega), self.k, self.lengths, self.age, float(self.beta),
                                   *self.weights(-0.5)))


class Linearisation:
    """The constraint rows a_c of the push-out, linearised at an iterate omega^m.

    ``nodes`` and ``k`` are the iterate's stem P(omega^m), ``Omega`` its cumulative
    rotation at the segment middles (used in space only).  The constraints are
    given by node index (1..n) and outer normal, one row per constraint.
    """

    def __init__(self, energy: Energy, nodes: np.ndarray, k: np.ndarray, Omega: np.ndarray):
        self.energy, self.nodes, self.k = energy, nodes, k
        if energy.dim == 2:
            self.c, self.d = rows_plane(k, energy.lengths)
        else:
            self.c, self.d = rows_space(k, energy.lengths, np.ascontiguousarray(Omega, dtype=float))

    def gram(self, node: np.ndarray, normal: np.ndarray) -> np.ndarray:
        """G = B B^T of the whitened rows in O(n + m^2), B never formed.

        (C_j - D_l) n_c = [I, -D_l] z_c with z_c = (C_j n_c, n_c), so with
        K_l = scale_l W_l^{-1/2} [I, -D_l],  G_cd = z_c . Q_{min(j_c, j_d)} z_d,
        Q_j = sum_{l<j} K_l^T K_l (prefix sums, kept only at the constraint nodes).
        """
        e = self.energy
        return gram_kernel(self.c, self.d, e.k, e.scale, *e.weights(0.5), _index(node), _rows(normal))

    def displacement(self, omega: np.ndarray, node: np.ndarray, normal: np.ndarray) -> np.ndarray:
        """a_c . omega for every constraint, in O(n + m): the prefix sums of ell omega and of
        ell D^T omega, (disp), (gomdef) at omega^m = 0."""
        return displacement_kernel(self.c, self.d, self.energy.lengths, columns(omega), _index(node), _rows(normal))

    def rotation(self, mu: np.ndarray, node: np.ndarray, normal: np.ndarray) -> np.ndarray:
        """Formula (410): omega from the multipliers mu_c, by suffix sums of mu C n and mu n; O(n + m)."""
        e = self.energy
        omega = rotation_kernel(self.c, self.d, e.k, e.decay, *e.weights(1.0),
                                np.ascontiguousarray(mu, dtype=float), _index(node), _rows(normal))
        return omega[:, 0] if e.dim == 2 else omega


def _index(node: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(node, dtype=np.int64)


def _rows(normal: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(normal, dtype=float)


def least_distance(gram: np.ndarray, h: np.ndarray) -> np.ndarray | None:
    """Multipliers mu >= 0 of  min |u|^2/2  s.t.  B u >= h, given G = B B^T.

    Lawson-Hanson: with G = R^T R, the program in z = R-coordinates is an LDP
    whose solution comes from NNLS on [R; h^T] w ~ e_{m+1}; then
    mu = w / (1 - h . w).  Returns None if the constraints are infeasible.
    """
    lam, vec = np.linalg.eigh(gram)
    r = np.sqrt(np.clip(lam, 0.0, None))[:, None] * vec.T
    e = np.vstack((r, h[None, :]))
    f = np.zeros(len(e))
    f[-1] = 1.0
    w, _ = nnls(e, f)
    denom = 1.0 - h @ w
    if denom <= 1e-12:
        return None
    return w / denom


def working_set(lin: Linearisation, node: np.ndarray, normal: np.ndarray, b: np.ndarray,
                warm: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """The QP  min J(omega)  s.t.  a_c . omega >= b_c  on all constraints, solved on a working set.

    Starting from the constraints that omega = 0 violates (b_c > 0) and the warm
    start ``warm`` (indices of constraints active before), solve the LDP on the
    working set, add every constraint its solution violates, and repeat.  The
    result satisfies every constraint with mu = 0 off the working set, so it is
    the QP's solution on all of them (KKT), at the cost of the few rows that matter.
    Returns the working set, its Gram matrix and mu on all constraints (None if
    the working set is infeasible: the rows vanish, (B)).
    """
    chosen = b > 0
    chosen[warm] = True
    work = np.flatnonzero(chosen)
    mu = np.zeros(len(b))
    gram = np.zeros((0, 0))
    while work.size:
        gram = lin.gram(node[work], normal[work])
        mu_work = least_distance(gram, b[work])
        if mu_work is None:
            return work, gram, None
        mu[:] = 0.0
        mu[work] = mu_work
        omega = lin.rotation(mu_work, node[work], normal[work])
        violated = (lin.displacement(omega, node, normal) < b) & ~chosen
        if not violated.any():
            break
        chosen |= violated
        work = np.flatnonzero(chosen)
    return work, gram, mu
