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

Every product with the rows is a prefix or suffix sum along the stem: the Gram
matrix G = B B^T of the whitened rows in O(n + m^2), B never formed; the
displacement a . omega of all constraints and omega from mu in O(n + m).  The
least-distance program is solved by scipy's NNLS (Lawson-Hanson's LDP reduction)
on a working set grown from the violated constraints.
"""
from __future__ import annotations

import numpy as np
from scipy.optimize import nnls

from .model import Model
from .stem import Stem


def columns(w: np.ndarray) -> np.ndarray:
    """Rotation vectors as (n, r): r = 1 in the plane (w is (n,)), r = 3 in space."""
    return w.reshape(len(w), -1)


def skew(v: np.ndarray) -> np.ndarray:
    """[v]_x per row: (n, 3, 3) in space; in the plane the row v^perp = (-v_2, v_1) as (n, 1, 2)."""
    if v.shape[-1] == 2:
        return np.stack((-v[:, 1], v[:, 0]), axis=-1)[:, None, :]
    z = np.zeros(len(v))
    return np.stack((np.stack((z, -v[:, 2], v[:, 1]), -1),
                     np.stack((v[:, 2], z, -v[:, 0]), -1),
                     np.stack((-v[:, 1], v[:, 0], z), -1)), axis=1)


def left_jacobian_transpose(phi: np.ndarray) -> np.ndarray:
    """J(phi)^T = I - a [phi]_x + b [phi]_x^2 per row of phi (n, 3); Taylor series for small |phi|."""
    theta2 = np.sum(phi ** 2, axis=1)
    theta = np.sqrt(theta2)
    small = theta < 1e-4
    safe = np.where(small, 1.0, theta)
    a = np.where(small, 0.5 - theta2 / 24, (1 - np.cos(safe)) / safe ** 2)
    b = np.where(small, 1 / 6 - theta2 / 120, (safe - np.sin(safe)) / safe ** 3)
    s = skew(phi)
    return np.eye(3) - a[:, None, None] * s + b[:, None, None] * (s @ s)


def cumulative_rotation(omega: np.ndarray, lengths: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Omega = int_0^s omega at each segment's middle, and over the whole grown part (pig)."""
    ell = lengths if omega.ndim == 1 else lengths[:, None]
    c = np.cumsum(omega * ell, axis=0)
    return c - omega * ell / 2, c[-1]


class Energy:
    """The deformation energy (E3)/(E33)/(E35) of the push-out at P(t_k-), and its metric.

    ``scale`` = (ell e^{-beta (t - sigma)})^{1/2} whitens the rows; ``decay`` =
    e^{-beta (t - sigma)}; W acts through :meth:`metric_inverse`.
    """

    def __init__(self, stem: Stem, model: Model):
        self.dim, self.k = stem.dim, stem.k
        self.c1, self.c2, self.beta = model.c1, model.c2, model.beta
        self.lengths, self.age = stem.lengths, stem.age
        self.decay = np.exp(-model.beta * self.age)
        self.scale = np.sqrt(self.lengths * self.decay)

    def metric_inverse(self, x: np.ndarray, power: float) -> np.ndarray:
        """W^{-power} x per segment, x of shape (n, r) or (n, r, q) (c1 on twist, c2 on bend)."""
        if self.dim == 2:
            return x * self.c2 ** -power
        k = self.k if x.ndim == 2 else self.k[:, :, None]
        along = np.sum(k * x, axis=1, keepdims=True) * k
        return along * self.c1 ** -power + (x - along) * self.c2 ** -power

    def __call__(self, omega: np.ndarray) -> float:
        """J(omega) of (E3)/(E33), computed with e^{+beta (t - s)} only on omega."""
        w = self.metric_inverse(columns(omega), -0.5)
        return float(0.5 * np.sum(self.lengths * np.exp(self.beta * self.age) * np.sum(w ** 2, axis=1)))


class Linearisation:
    """The constraint rows a_c of the push-out, linearised at an iterate omega^m.

    ``nodes`` and ``k`` are the iterate's stem P(omega^m), ``Omega`` its cumulative
    rotation at the segment middles (used in space only).  The constraints are
    given by node index (1..n) and outer normal, one row per constraint.
    """

    def __init__(self, energy: Energy, nodes: np.ndarray, k: np.ndarray, Omega: np.ndarray):
        self.energy, self.nodes, self.k = energy, nodes, k
        ell = energy.lengths[:, None, None]
        if energy.dim == 2:
            f = ell * skew(k)
        else:
            f = ell * (left_jacobian_transpose(Omega) @ skew(k))
        self.c = np.concatenate((np.zeros((1,) + f.shape[1:]), np.cumsum(f, axis=0)))
        self.d = self.c[:-1] + f / 2

    def _centred(self, node: np.ndarray):
        """C and D shifted by the mean C of the constraint nodes: C_j - D_l is unchanged,
        and the prefix sums are taken on small numbers."""
        shift = self.c[node].mean(axis=0) if node.size else 0.0
        return self.c - shift, self.d - shift

    def gram(self, node: np.ndarray, normal: np.ndarray) -> np.ndarray:
        """G = B B^T of the whitened rows in O(n + m^2), B never formed.

        (C_j - D_l) n_c = [I, -D_l] z_c with z_c = (C_j n_c, n_c), so with
        K_l = scale_l W_l^{-1/2} [I, -D_l],  G_cd = z_c . Q_{min(j_c, j_d)} z_d,
        Q_j = sum_{l<j} K_l^T K_l (prefix sums).
        """
        c, d = self._centred(node)
        z = np.concatenate((np.einsum("mrd,md->mr", c[node], normal), normal), axis=1)
        r = c.shape[1]
        lever = np.concatenate((np.broadcast_to(np.eye(r), (len(d), r, r)), -d), axis=2)
        k = self.energy.metric_inverse(lever * self.energy.scale[:, None, None], 0.5)
        q = np.concatenate((np.zeros((1,) + (z.shape[1],) * 2), np.cumsum(np.einsum("lrp,lrq->lpq", k, k), axis=0)))
        nearer = np.minimum.outer(node, node)
        return np.einsum("cp,cdpq,dq->cd", z, q[nearer], z)

    def displacement(self, omega: np.ndarray, node: np.ndarray, normal: np.ndarray) -> np.ndarray:
        """a_c . omega for every constraint, in O(n + m): the prefix sums of ell omega and of
        ell D^T omega, (disp), (gomdef) at omega^m = 0."""
        c, d = self._centred(node)
        turn = columns(omega) * self.energy.lengths[:, None]
        s1 = np.concatenate((np.zeros((1, turn.shape[1])), np.cumsum(turn, axis=0)))[node]
        s2 = np.concatenate((np.zeros((1, d.shape[2])), np.cumsum(np.einsum("lrd,lr->ld", d, turn), axis=0)))[node]
        return np.einsum("mr,mrd,md->m", s1, c[node], normal) - np.sum(s2 * normal, axis=1)

    def rotation(self, mu: np.ndarray, node: np.ndarray, normal: np.ndarray) -> np.ndarray:
        """Formula (410): omega from the multipliers mu_c, by suffix sums of mu C n and mu n; O(n + m)."""
        c, d = self._centred(node)
        n_seg = len(d)
        t1 = np.zeros((n_seg + 1, c.shape[1]))
        t2 = np.zeros((n_seg + 1, normal.shape[1]))
        np.add.at(t1, node, mu[:, None] * np.einsum("mrd,md->mr", c[node], normal))
        np.add.at(t2, node, mu[:, None] * normal)
        t1 = np.cumsum(t1[::-1], axis=0)[::-1][1:]  # sum over the constraints at nodes j > l
        t2 = np.cumsum(t2[::-1], axis=0)[::-1][1:]
        x = (t1 - np.einsum("lrd,ld->lr", d, t2)) * self.energy.decay[:, None]
        omega = self.energy.metric_inverse(x, 1.0)
        return omega[:, 0] if self.energy.dim == 2 else omega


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
    work = np.union1d(np.flatnonzero(b > 0), warm)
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
        violated = np.flatnonzero(lin.displacement(omega, node, normal) < b)
        violated = np.setdiff1d(violated, work)
        if violated.size == 0:
            break
        work = np.union1d(work, violated)
    return work, gram, mu
