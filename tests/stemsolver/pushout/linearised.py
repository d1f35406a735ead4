"""The linearised push-out problem (mino)-(const3), built densely from its definition.

Independent of :mod:`stemsolver.pushout.dual`: the constraint rows are the first-order
displacement (disp), (gomdef) of node P_j along its outer normal n_j when segment
l < j turns by ell_l omega_l about its midpoint M_l,

    A_jl = ell_l (P_j - M_l) x n_j          (a scalar in the plane, a vector in space),

and the energy (E33) is 1/2 sum_l ell_l e^{beta (t - sigma_l)} omega_l . W_l omega_l with
W = c1 k k^T + c2 (I - k k^T) (W = c2 in the plane).  The KKT conditions of
min energy s.t. Phi_j + A_j omega >= 0 are omega = D^{-1} A^T mu (410) with
D = diag(ell e^{beta (t - sigma)} W), mu >= 0, feasibility and mu_j (Phi_j + A_j omega) = 0.
"""
from __future__ import annotations

import numpy as np
from scipy.optimize import linprog, nnls


def cross2(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b: the scalar a_x b_y - a_y b_x in the plane, the vector product in space."""
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0] if a.shape[-1] == 2 else np.cross(a, b)


def dense_rows(stem, nodes: np.ndarray, node: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """A (m, n) or (m, n, 3): row j is the move of P_{node_j} along normal_j per unit omega_l."""
    mid = nodes[:-1] + 0.5 * stem.lengths[:, None] * stem.k
    rows = []
    for j, n_j in zip(node, normal):
        weight = stem.lengths * (np.arange(stem.n) < j)
        lever = cross2(nodes[j] - mid, np.broadcast_to(n_j, mid.shape))
        rows.append(weight * lever if stem.dim == 2 else weight[:, None] * lever)
    return np.array(rows).reshape((len(node),) + stem.k.shape[:stem.dim - 1])


def inverse_energy_weights(stem, model, x: np.ndarray) -> np.ndarray:
    """D^{-1} x per segment, D = ell e^{beta (t - sigma)} W of (E33)."""
    sigma = np.arange(stem.n) * stem.ds + stem.h / 2  # birth of each segment's middle cell
    scale = 1.0 / (stem.lengths * np.exp(model.beta * (stem.t - sigma)))
    if stem.dim == 2:
        return x * scale / model.c2
    along = np.sum(x * stem.k, axis=-1, keepdims=True) * stem.k
    return (along / model.c1 + (x - along) / model.c2) * scale[:, None]


def omega_of(stem, model, rows: np.ndarray, mu: np.ndarray) -> np.ndarray:
    """omega = D^{-1} A^T mu (410)."""
    return inverse_energy_weights(stem, model, np.tensordot(mu, rows, axes=1))


def displacement(rows: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """A omega: the first-order normal move of each constrained node."""
    return rows.reshape(len(rows), -1) @ omega.reshape(-1)


def kkt_residual(stem, model, nodes, node_all, normal_all, phi_all, work, mu) -> tuple[float, float]:
    """(relative KKT residual, |omega| / depth) of multipliers ``mu`` on the constraints ``work``.

    Feasibility is checked on every candidate (``node_all``, ``normal_all``, ``phi_all``),
    complementarity on the working set; both relative to the depth and the largest mu.
    """
    rows = dense_rows(stem, nodes, node_all, normal_all)
    omega = omega_of(stem, model, rows[work], mu)
    slack = phi_all + displacement(rows, omega)
    depth = max(float(np.abs(phi_all[work]).max()), np.finfo(float).tiny)
    infeasibility = max(-slack.min(), 0.0) / depth
    complementarity = float(np.abs(mu * slack[work]).max() / (max(mu.max(), np.finfo(float).tiny) * depth))
    size = float(np.sqrt(max(mu @ displacement(rows[work], omega), 0.0))) / depth
    return max(infeasibility, complementarity, -min(mu.min(), 0.0) / max(mu.max(), np.finfo(float).tiny)), size


def cancelling_rows(rows: np.ndarray, b: np.ndarray, tol: float = 1e-6) -> bool:
    """Is A omega >= b infeasible for every omega, the rows vanishing or cancelling (B)?

    Farkas: it is iff some y >= 0 has A^T y = 0 and b . y > 0.  An LP (scipy's HiGHS)
    maximises b . y over sum y = 1, y >= 0, |A^T y| <= tol max_i |A_i| componentwise; the
    rows cancel if that maximum is more than 1e-3 max |b| (the relaxation alone gives b . y
    of order tol |b|).
    """
    A = rows.reshape(len(b), -1)
    bound = tol * max(float(np.linalg.norm(A, axis=1).max()), np.finfo(float).tiny)
    found = linprog(-b, A_ub=np.vstack((A.T, -A.T)), b_ub=np.full(2 * A.shape[1], bound),
                    A_eq=np.ones((1, len(b))), b_eq=[1.0], bounds=(0, None), method="highs")
    return bool(found.status == 0 and -found.fun > 1e-3 * np.abs(b).max())


def least_turn(stem, model, rows: np.ndarray, b: np.ndarray) -> float:
    """The largest |int_0^s omega| of the least-energy omega with A omega >= b (inf: no omega).

    min (E33) s.t. A omega >= b is, with G = A D^{-1} A^T = B B^T (B = V Lambda^{1/2} from the
    eigenvectors of G), the least-distance program min |x| s.t. B x >= b, x = B^T y, solved
    by Lawson and Hanson's reduction to an NNLS (scipy's, an active-set method that ends on
    the exact optimum): u >= 0 minimising |[B^T; b^T] u - e_last|, y = u / (1 - b . u),
    omega = D^{-1} A^T y (410).  The program is infeasible when 1 - b . u vanishes; to
    rounding, when the omega it gives does not meet the rows (to 1e-6 of the largest b).
    """
    A = rows.reshape(len(b), -1)
    gram = A @ np.array([inverse_energy_weights(stem, model, row.reshape(stem.k.shape[:stem.dim - 1])).reshape(-1)
                         for row in A]).T
    lam, V = np.linalg.eigh(gram)
    B = V * np.sqrt(np.maximum(lam, 0.0))
    u, _ = nnls(np.vstack((B.T, b)), np.eye(len(b) + 1)[-1], maxiter=50 * (len(b) + 1))
    slack = 1.0 - b @ u
    omega = omega_of(stem, model, rows, u / slack) if slack > 0 else None
    if omega is None or np.any(A @ omega.reshape(-1) < b - 1e-6 * np.abs(b).max()):
        return float("inf")  # no omega meets the rows, to rounding: they cancel
    turned = np.cumsum(omega * stem.lengths) if stem.dim == 2 else np.cumsum(omega * stem.lengths[:, None], axis=0)
    return float(np.abs(turned).max()) if stem.dim == 2 else float(np.linalg.norm(turned, axis=1).max())
