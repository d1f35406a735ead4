"""The push-out's linearisation (the kernels of ``stemsolver.pushout.dual``) against dense definitions.

The oracle is the exact rotation (pig) itself, written here independently
(scipy's Rotation in space): P_j(omega) = sum_{l<j} ell_l R[Omega_l] k_l with
Omega_l the cumulative rotation at the middle of segment l.  Its Jacobian,
by central differences at an iterate omega^m far from 0 (so that the left
Jacobian of SO(3) matters), gives the dense constraint rows A; the energy
(E33) gives the dense metric H.  The O(n) prefix-sum pieces must equal

- the displacement a_c . delta = (A delta)_c,
- the Gram matrix A H^{-1} A^T of the whitened rows,
- omega from mu, (410): H^{-1} A^T mu,

and the working-set QP must equal the QP on all constraints.
"""
from __future__ import annotations

import numpy as np
import pytest

from scipy.optimize import nnls

from stemsolver.pushout.dual import constraint_sums, energy_metric, gram_block, rotation, working_set
from stemsolver.geometry.vectors import columns, midpoint_sums
from stemsolver.problem.model import Model
from stemsolver.problem.stem import Stem

from tests.stemsolver.pushout.pushout_oracle import exact_nodes
from tests.stemsolver.pushout.rows import linearise

MODEL = Model(beta=2.0, c1=0.3, c2=1.7)


def problem(dim: int, n: int = 60, m: int = 12, seed: int = 1):
    """A random stem P(t_k-), an iterate omega^m with |Omega| up to ~0.5 rad, m constraints, one of
    them at the tip (node n: the prefix sums over the whole stem)."""
    rng = np.random.default_rng(seed)
    k = rng.normal(size=(n, dim)) + 2.0
    k /= np.linalg.norm(k, axis=1, keepdims=True)
    stem = Stem(k, np.full(n, 0.05), 0.05)
    stem.t += 0.3
    omega_m = 0.3 * rng.normal(size=n if dim == 2 else (n, 3))
    node = np.sort(np.append(rng.choice(np.arange(2, n), m - 1, replace=False), n))
    normal = rng.normal(size=(m, dim))
    return stem, omega_m, node, normal / np.linalg.norm(normal, axis=1, keepdims=True), rng


class Linearised:
    """The rows C, D of the kernels at an iterate (tangents k, cumulative rotation Omega), with
    the metric of P(t_k-), and the kernels' products in the shapes of the dense definitions."""

    def __init__(self, stem: Stem, k: np.ndarray, Omega: np.ndarray):
        self.stem, self.metric = stem, energy_metric(stem, stem.lengths, MODEL)
        self.c, self.d = linearise(k, stem.lengths, np.ascontiguousarray(Omega))

    def gram(self, node, normal):
        """The whole Gram matrix of the factors of ``constraint_sums``."""
        _, y, z = self.sums(np.zeros(self.stem.k.shape[:self.stem.dim - 1]), node, normal)
        every = np.arange(len(node))
        return gram_block(y, z, every, every)

    def sums(self, omega, node, normal):
        return constraint_sums(self.c, self.d, self.metric, self.stem.lengths, columns(omega), node, normal)

    def displacement(self, omega, node, normal):
        return self.sums(omega, node, normal)[0]

    def rotation(self, mu, node, normal):
        omega = rotation(self.c, self.d, self.metric, mu, node, normal)
        return omega[:, 0] if self.stem.dim == 2 else omega


def linearisation(stem: Stem, omega_m: np.ndarray) -> Linearised:
    inner = midpoint_sums(columns(omega_m), stem.lengths)[0]
    nodes = exact_nodes(stem.k, stem.lengths, omega_m)
    return Linearised(stem, np.diff(nodes, axis=0) / stem.lengths[:, None], inner[:, 0] if stem.dim == 2 else inner)


def least_distance(gram: np.ndarray, h: np.ndarray) -> np.ndarray:
    """mu of  min |u|^2/2  s.t.  B u >= h  by Lawson-Hanson's LDP with scipy's NNLS (G = R^T R by eigh)."""
    lam, vec = np.linalg.eigh(gram)
    e = np.vstack((np.sqrt(np.clip(lam, 0.0, None))[:, None] * vec.T, h[None, :]))
    w = nnls(e, np.eye(len(e))[-1])[0]
    return w / (1.0 - h @ w)


def dense_rows(stem: Stem, omega_m: np.ndarray, node: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """A (m, n r): d (n_c . P_j(omega)) / d omega at omega^m, by central differences."""
    flat = omega_m.reshape(-1)
    step = 1e-6
    rows = np.zeros((len(node), flat.size))
    for i in range(flat.size):
        e = np.zeros(flat.size)
        e[i] = step
        plus, minus = (exact_nodes(stem.k, stem.lengths, (flat + s).reshape(omega_m.shape)) for s in (e, -e))
        rows[:, i] = np.sum((plus[node] - minus[node]) * normal, axis=1) / (2 * step)
    return rows


def dense_metric_inverse(stem: Stem) -> np.ndarray:
    """H^{-1} of (E33): block-diagonal, H_l = ell_l e^{beta (t - s_l)} (c1 k k^T + c2 (I - k k^T))."""
    weight = stem.lengths * np.exp(MODEL.beta * stem.age)
    if stem.dim == 2:
        return np.diag(1 / (weight * MODEL.c2))
    kk = np.einsum("lp,lq->lpq", stem.k, stem.k)
    blocks = (kk / MODEL.c1 + (np.eye(3) - kk) / MODEL.c2) / weight[:, None, None]
    full = np.zeros((3 * stem.n, 3 * stem.n))
    for l, block in enumerate(blocks):
        full[3 * l:3 * l + 3, 3 * l:3 * l + 3] = block
    return full


@pytest.fixture(params=[2, 3], ids=["plane", "space"])
def case(request):
    stem, omega_m, node, normal, rng = problem(request.param)
    return stem, omega_m, node, normal, rng, linearisation(stem, omega_m), dense_rows(stem, omega_m, node, normal)


def test_displacement_is_the_derivative_of_the_exact_rotation(case):
    stem, omega_m, node, normal, rng, lin, rows = case
    delta = rng.normal(size=omega_m.shape)
    np.testing.assert_allclose(lin.displacement(delta, node, normal), rows @ delta.reshape(-1),
                               rtol=0, atol=1e-7 * np.abs(rows @ delta.reshape(-1)).max())


def test_the_left_jacobian_matters_in_space():
    """Taken at the identity (rows of omega^m = 0 moved to the iterate's positions), the rows would
    be wrong by O(|Omega|): the test above sees the left Jacobian of SO(3)."""
    stem, omega_m, node, normal, rng = problem(3)
    lin = linearisation(stem, omega_m)
    nodes = exact_nodes(stem.k, stem.lengths, omega_m)
    naive = Linearised(stem, np.diff(nodes, axis=0) / stem.lengths[:, None], np.zeros_like(omega_m))
    delta = rng.normal(size=omega_m.shape)
    exact, wrong = lin.displacement(delta, node, normal), naive.displacement(delta, node, normal)
    assert np.abs(exact - wrong).max() > 1e-2 * np.abs(exact).max()


def test_gram_by_prefix_sums_is_the_dense_gram(case):
    stem, omega_m, node, normal, rng, lin, rows = case
    dense = rows @ dense_metric_inverse(stem) @ rows.T
    np.testing.assert_allclose(lin.gram(node, normal), dense, rtol=0, atol=1e-7 * np.abs(dense).max())


def test_rotation_from_mu_is_410(case):
    stem, omega_m, node, normal, rng, lin, rows = case
    mu = rng.uniform(0, 1, size=len(node))
    dense = (dense_metric_inverse(stem) @ rows.T @ mu).reshape(omega_m.shape)
    np.testing.assert_allclose(lin.rotation(mu, node, normal), dense, rtol=0, atol=1e-7 * np.abs(dense).max())


@pytest.mark.parametrize("start", ["cold", "warm"])
def test_working_set_solves_the_qp_on_all_constraints(case, start):
    """KKT on every constraint: the working set's omega is that of the full least-distance program,
    from the first working set of a cold iterate (Phi = -b: omega^m = 0 violates what b > 0 asks) and
    of a warm one that holds every constraint out (Phi > 0: the working set starts empty and grows by
    the constraints its solutions violate)."""
    stem, omega_m, node, normal, rng, lin, rows = case
    b = rng.normal(size=len(node)) * np.abs(rows).max() * 0.05
    assert np.any(b <= 0) and np.any(b > 0)
    phi = -b if start == "cold" else np.abs(b) + 1e-3
    _, y, z = lin.sums(omega_m, node, normal)
    work, _, mu, omega, feasible = working_set(lin.c, lin.d, lin.metric, node, normal, b, y, z,
                                               np.zeros(len(b), dtype=bool), phi)
    assert feasible
    full = least_distance(rows @ dense_metric_inverse(stem) @ rows.T, b)
    assert np.all(np.delete(mu, work) == 0)  # mu on every constraint: zero off the working set
    np.testing.assert_allclose(mu, full, rtol=0, atol=1e-5 * full.max())
    omega_work = lin.rotation(mu[work], node[work], normal[work])
    np.testing.assert_array_equal(omega.reshape(omega_work.shape), omega_work)
    omega_full = (dense_metric_inverse(stem) @ rows.T @ full).reshape(omega_m.shape)
    np.testing.assert_allclose(omega_work, omega_full, rtol=0, atol=1e-6 * np.abs(omega_full).max())
    slack = rows @ omega_work.reshape(-1) - b
    assert slack.min() >= -1e-7 * np.abs(b).max()  # the accuracy of the central differences
