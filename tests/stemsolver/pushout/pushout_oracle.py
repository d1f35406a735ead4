"""Independent definitions of the push-out problem (mino)-(const3), (pig), for the tests.

``exact_nodes`` is the exact rotation (pig) written with scipy's Rotation in
space; ``slsqp_exact`` solves the nonlinear problem with scipy's SLSQP.  Neither
uses the solver's code.
"""
from __future__ import annotations

import numpy as np
from scipy.optimize import minimize
from scipy.spatial.transform import Rotation


def exact_nodes(k0: np.ndarray, lengths: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """P(omega) by (pig): the tangents k0 turned by the cumulative rotation at each segment's middle."""
    turn = omega * (lengths if omega.ndim == 1 else lengths[:, None])
    Omega = np.cumsum(turn, axis=0) - turn / 2
    if k0.shape[1] == 2:
        k = np.column_stack((np.cos(Omega) * k0[:, 0] - np.sin(Omega) * k0[:, 1],
                             np.sin(Omega) * k0[:, 0] + np.cos(Omega) * k0[:, 1]))
    else:
        k = Rotation.from_rotvec(Omega).apply(k0)
    return np.concatenate((np.zeros((1, k0.shape[1])), np.cumsum(lengths[:, None] * k, axis=0)))


def slsqp_exact(stem, obstacles, model) -> tuple[np.ndarray, float]:
    """min (E33) subject to Phi_i(P_j(omega)) >= 0 at every node and obstacle, P(omega) by (pig).

    Variables are whitened, u_l = (ell_l e^{beta (t - s_l)} W_l)^{1/2} omega_l, so the energy is
    |u|^2 / 2 (unscaled, the weights of old segments limit SLSQP to about 1e-5); the constraint
    Jacobian is by central differences.
    """
    weight = stem.lengths * np.exp(model.beta * stem.age)
    if stem.dim == 2:
        root = np.sqrt(weight * model.c2)
        to_omega = lambda u: u / root  # noqa: E731
    else:
        kk = np.einsum("lp,lq->lpq", stem.k, stem.k)
        inv_root = (kk / np.sqrt(model.c1) + (np.eye(3) - kk) / np.sqrt(model.c2)) / np.sqrt(weight)[:, None, None]
        to_omega = lambda u: np.einsum("lpq,lq->lp", inv_root, u.reshape(-1, 3))  # noqa: E731

    def phi(u):
        P = exact_nodes(stem.k, stem.lengths, to_omega(u))[1:]
        return np.concatenate([o.sdist(P)[0] for o in obstacles])

    def jac(u, step=1e-7):
        return np.column_stack([(phi(u + e) - phi(u - e)) / (2 * step) for e in np.eye(u.size) * step])

    size = stem.n * (1 if stem.dim == 2 else 3)
    result = minimize(lambda u: 0.5 * u @ u, np.zeros(size), jac=lambda u: u, method="SLSQP",
                      constraints={"type": "ineq", "fun": phi, "jac": jac}, options={"ftol": 1e-16, "maxiter": 500})
    assert result.success, result.message
    return to_omega(result.x), 0.5 * result.x @ result.x
