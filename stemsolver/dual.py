"""The linearised push-out problem (mino)-(const3) and its dual.

At time t_k the grown part [0, t_k] may penetrate an obstacle.  We seek the
rotation field omega of least elastic energy (E3)/(E33),

    1/2 sum_l ell_l e^{beta (t - sigma_l)} omega_l . W omega_l,
    W = c1 k k^T + c2 (I - k k^T)      (W = c2 in the plane),

subject to the linearised constraints at the candidate nodes j (those with
Phi(P_j) < contact_margin * ds), one for each obstacle that near (a node in the
concave corner of two overlapping shapes must leave both at once):

    Phi(P_j) + sum_{l < j} ell_l omega_l . ((P_j - M_l) x n_j) >= 0,

where M_l is the midpoint of segment l (the pivot of its rotation) and n_j the
outer normal: n_j . (omega x (P_j - M_l)) is the first-order displacement (disp),
(gomdef) of P_j along n_j.  In whitened variables u_l = (ell_l e^{beta(t-s_l)} W)^{1/2}
omega_l the energy is |u|^2 / 2 and the rows carry e^{-beta (t - s)/2}, never
e^{+beta (t - s)} (stiff weights stay representable).

The problem is a least-distance program.  Its dual is a non-negative QP in the
multipliers mu_j >= 0, one per candidate node: they are the point masses of
the measure mu_k on the contact set chi (Lemma 4), and the minimiser is (410):

    omega_l = e^{-beta (t - s_l)} W^{-1} sum_{j > l} mu_j (P_j - M_l) x n_j.

A note on the sign: with mu >= 0 this is -e^{-beta(t-s)} int n x (P(s') - P(s)) d mu(s'),
the sign of (RC), (nc4) and (410).  The planar equation (2d) prints the obstacle
term with a minus in front of the same positive integrand, which would pull the
stem into the obstacle; the sign used here is the one that pushes out, derived
from the constraint above, and the tests check that it does.

The least-distance program is solved through scipy's NNLS (Lawson-Hanson's LDP
reduction) on the Gram matrix G = B B^T of the whitened rows, built from prefix
sums without forming B, on a working set of the candidates grown from the
penetrating nodes; the operator that iterates it is :mod:`stemsolver.pushout`.
"""
from __future__ import annotations

import numpy as np
from scipy.optimize import nnls

from .geometry import cross, spin
from .model import Model
from .stem import Stem


def metric_inverse(stem: Stem, model: Model, x: np.ndarray, power: float) -> np.ndarray:
    """Apply W^{-power} per segment (W of (E33): c1 on twist, c2 on bend)."""
    if stem.dim == 2:
        return x * model.c2 ** -power
    k = stem.k
    along = np.sum(k * x, axis=-1, keepdims=True) * k
    return along * model.c1 ** -power + (x - along) * model.c2 ** -power


def constraint_rows(stem: Stem, model: Model, nodes: np.ndarray, cand: np.ndarray,
                    normal: np.ndarray) -> np.ndarray:
    """Whitened rows B (m, n) or (m, n, 3): B u is the displacement of P_j along n_j."""
    mid = stem.midpoints(nodes)
    lever = nodes[cand][:, None, :] - mid[None, :, :]
    rows = cross(lever, normal[:, None, :])
    rows = rows * (np.arange(stem.n)[None, :] < cand[:, None]).reshape(rows.shape[:2] + (1,) * (rows.ndim - 2))
    scale = np.sqrt(stem.lengths) * np.exp(-0.5 * model.beta * stem.age)
    if stem.dim == 2:
        return rows * scale * model.c2 ** -0.5
    return metric_inverse(stem, model, rows * scale[:, None], 0.5)


def constraint_gram(stem: Stem, model: Model, nodes: np.ndarray, cand: np.ndarray,
                    normal: np.ndarray) -> np.ndarray:
    """G = B B^T of the whitened rows of :func:`constraint_rows` in O(n + m^2), B never formed.

    The row of node j on segment l < j is C_l ((P_j - M_l) x n_j), C_l =
    (ell_l e^{-beta (t - s_l)})^{1/2} W_l^{-1/2}.  The lever term is linear in
    z_j = (P_j x n_j, n_j): (P_j - M_l) x n_j = A_l z_j with A_l = [1, -[M_l]_x], so
    G_ij = z_i . Q_{min(i, j)} z_j with the prefix sums Q_j = sum_{l < j} (C_l A_l)^T (C_l A_l).
    ``cand`` are sorted node indices (1..n); coordinates are centred on the candidate
    nodes, the lever arms P_j - M_l being translation invariant.
    """
    origin = nodes[cand].mean(axis=0)
    p, mid = nodes[cand] - origin, stem.midpoints(nodes) - origin
    scale = np.sqrt(stem.lengths) * np.exp(-0.5 * model.beta * stem.age)
    if stem.dim == 2:
        z = np.column_stack((cross(p, normal), normal))
        lever = np.column_stack((np.ones(stem.n), mid[:, 1], -mid[:, 0]))
        f = (lever * (scale * model.c2 ** -0.5)[:, None])[:, None, :]
    else:
        z = np.concatenate((cross(p, normal), normal), axis=1)
        basis = np.broadcast_to(np.eye(3)[:, None, :], (3, stem.n, 3))
        columns = np.concatenate((basis, cross(basis, mid[None])), axis=0) * scale[None, :, None]
        f = np.moveaxis(metric_inverse(stem, model, columns, 0.5), 0, -1)
    q = np.concatenate((np.zeros((1,) + (f.shape[-1],) * 2), np.cumsum(np.einsum("lrq,lrp->lqp", f, f), axis=0)))
    upper = np.triu(np.einsum("iqp,ip->iq", q[cand], z) @ z.T)
    return upper + np.triu(upper, 1).T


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


def omega_from_mu(stem: Stem, model: Model, nodes: np.ndarray, mu: np.ndarray,
                  normal: np.ndarray) -> np.ndarray:
    """Formula (410) in O(n): omega_l = e^{-beta(t - s_l)} W^{-1} sum_{j>l} mu_j (P_j - M_l) x n_j.

    ``mu`` and ``normal`` are given at the nodes 1..n; suffix sums of mu_j P_j x n_j
    and of mu_j n_j give the sum for every l at once.
    """
    weighted_n = mu[:, None] * normal
    s1 = np.cumsum(cross(nodes[1:], weighted_n)[::-1], axis=0)[::-1]
    s2 = np.cumsum(weighted_n[::-1], axis=0)[::-1]
    x = s1 - cross(stem.midpoints(nodes), s2)
    x = x * (np.exp(-model.beta * stem.age) if stem.dim == 2 else np.exp(-model.beta * stem.age)[:, None])
    return metric_inverse(stem, model, x, 1.0)


def normal_displacement(stem: Stem, nodes: np.ndarray, omega: np.ndarray, idx: np.ndarray,
                        normal: np.ndarray) -> np.ndarray:
    """First-order displacement (disp), (gomdef) of the nodes idx (1..n) along their normals:
    sum_{l < j} ell_l omega_l . ((P_j - M_l) x n_j) = S1_j . (P_j x n_j) - n_j . S2_j, with the
    prefix sums S1 of ell omega and S2 of ell omega x M; O(n) for all the nodes at once.
    """
    origin = nodes[idx].mean(axis=0)
    turn = omega * (stem.lengths if stem.dim == 2 else stem.lengths[:, None])
    s1 = np.concatenate((np.zeros((1,) + turn.shape[1:]), np.cumsum(turn, axis=0)))[idx]
    s2 = np.concatenate((np.zeros((1, stem.dim)), np.cumsum(spin(turn, stem.midpoints(nodes) - origin), axis=0)))[idx]
    a = cross(nodes[idx] - origin, normal)
    return (s1 * a if stem.dim == 2 else np.sum(s1 * a, axis=1)) - np.sum(normal * s2, axis=1)


def node_reaction(n: int, at: np.ndarray, mu: np.ndarray, normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Point masses of mu_k at the nodes 1..n and their mean normals, from multipliers mu_c of
    constraints at the nodes ``at`` (0-based): mass_j nbar_j = sum_{c at j} mu_c n_c, the
    reaction int n dmu of (omek) that :func:`omega_from_mu` needs."""
    mass = np.zeros(n)
    np.add.at(mass, at, mu)
    force = np.zeros((n, normal.shape[1]))
    np.add.at(force, at, mu[:, None] * normal)
    return mass, force / np.where(mass > 0, mass, 1.0)[:, None]


def working_set(stem: Stem, model: Model, nodes: np.ndarray, cand: np.ndarray, phi: np.ndarray,
                normal: np.ndarray, at: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """The least-distance program on the candidates, solved on a working set of them.

    Starting from the penetrating nodes, solve the LDP on the working set, add every
    candidate whose linearised constraint Phi + (disp) >= 0 the solution violates, and
    repeat.  The result satisfies all candidate constraints with mu = 0 off the working
    set, so it is the LDP's solution on all candidates (KKT), at the cost of the few
    rows that matter: O(n) per round instead of O(m^3) for m candidates.
    ``cand`` index the constraints ``phi``, ``normal``; ``at`` gives each one's node
    (0-based, sorted), the identity when every node has one constraint; a node near
    two obstacles has one for each.
    Returns the working set (indices into ``phi``), its Gram matrix and mu (None if infeasible).
    """
    at = np.arange(len(phi)) if at is None else at
    work = cand[phi[cand] < 0]
    if work.size == 0:
        work = cand[[int(np.argmin(phi[cand]))]]
    while True:
        gram = constraint_gram(stem, model, nodes, at[work] + 1, normal[work])
        mu = least_distance(gram, -phi[work])
        if mu is None:
            return work, gram, None
        omega = omega_from_mu(stem, model, nodes, *node_reaction(stem.n, at[work], mu, normal[work]))
        rest = np.setdiff1d(cand, work)
        if rest.size == 0:
            return work, gram, mu
        violated = rest[phi[rest] + normal_displacement(stem, nodes, omega, at[rest] + 1, normal[rest]) < 0]
        if violated.size == 0:
            return work, gram, mu
        work = np.union1d(work, violated)


def energy(stem: Stem, model: Model, omega: np.ndarray) -> float:
    """Deformation energy (E3)/(E33) of omega, computed without e^{+beta(t-s)}."""
    w = metric_inverse(stem, model, omega, -0.5) if stem.dim == 3 else omega * model.c2 ** 0.5
    w2 = w ** 2 if stem.dim == 2 else np.sum(w ** 2, axis=-1)
    return float(0.5 * np.sum(stem.lengths * np.exp(model.beta * stem.age) * w2))


def cumulative_rotation(stem: Stem, omega: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """int_0^s omega at each segment midpoint, and over the whole grown part (pig)."""
    lengths = stem.lengths if stem.dim == 2 else stem.lengths[:, None]
    c = np.cumsum(omega * lengths, axis=0)
    return c - omega * lengths / 2, c[-1]
