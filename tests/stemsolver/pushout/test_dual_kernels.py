"""The dual's kernels where the tests of whole programs do not reach: the left Jacobian below
the norm of Omega where its Taylor series is used, the Gram matrix of constraints far from the
root and in any order, the Cholesky factor of the passive set at every scale as columns enter
and leave it, and the least-distance
program's verdict on feasibility at every scale of h and on rows that vanish.

Each is checked against an independent computation: the series J(phi) = sum_k [phi]_x^k / (k+1)!
of the left Jacobian of SO(3), the whitened rows B formed densely from the stem's segments,
numpy's Cholesky and solve, and the closed form of a two-row program."""
from __future__ import annotations

import numpy as np
import pytest

from stemsolver.pushout.dual import (INFEASIBLE, constraint_sums, energy_metric, factor_append, factor_drop, factor_solve,
                                     gram_block, least_distance, levers, metric_of, working_set)
from stemsolver.pushout.sqp import at_rest, iterate, rows
from stemsolver.problem.model import Model
from stemsolver.problem.stem import Stem

from tests.stemsolver.pushout.rows import linearise, rows_plane, rows_space
from tests.stemsolver.pushout.test_least_distance import check


def hat(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def left_jacobian(phi: np.ndarray) -> np.ndarray:
    """sum_k [phi]_x^k / (k+1)!, summed until the terms are below rounding."""
    total, term = np.eye(3), np.eye(3)
    for k in range(1, 30):
        term = term @ hat(phi) / (k + 1)
        total = total + term
    return total


@pytest.mark.parametrize("norm", [3e-5, 1.1e-4, 3e-3, 0.049, 0.051, 0.3])
def test_the_rows_in_space_carry_the_left_jacobian_at_every_norm_of_omega(norm):
    """F_l = C_{l+1} - C_l = ell_l J(Omega_l)^T [k_l]_x, on both sides of the series' threshold
    SMALL_TURN (0.05): to rounding below it, where the quotients would lose eps / |phi|^2."""
    rng = np.random.default_rng(4)
    n = 12
    k = rng.normal(size=(n, 3))
    k /= np.linalg.norm(k, axis=1, keepdims=True)
    ell = rng.uniform(0.5, 2.0, size=n)
    Omega = rng.normal(size=(n, 3))
    Omega *= norm / np.linalg.norm(Omega, axis=1, keepdims=True)
    C, D = rows_space(k, ell, Omega)
    F = np.array([ell[l] * left_jacobian(Omega[l]).T @ hat(k[l]) for l in range(n)])
    # above the threshold (1 - cos|phi|) / |phi|^2 loses eps / |phi|^2 to cancellation, times |phi| in J
    atol = ell.max() * (2e-15 if norm < 0.05 else 4 * 2.2e-16 / norm)
    np.testing.assert_allclose(C[1:] - C[:-1], F, rtol=0, atol=atol)
    np.testing.assert_allclose(C[0], 0.0)
    np.testing.assert_allclose(D, C[:-1] + F / 2, rtol=0, atol=atol * n)


def dense_gram_plane(k, ell, scale, c2, node, normal):
    """B B^T with B_cl = scale_l c2^{-1/2} (P_j - M_l) x n_c for l < j, the segment l to the node j
    summed from the segments between them (never from the root)."""
    m, n = len(node), len(ell)
    B = np.zeros((m, n))
    seg = ell[:, None] * k
    for c in range(m):
        for l in range(node[c]):
            lever = seg[l] / 2 + seg[l + 1:node[c]].sum(axis=0)
            B[c, l] = scale[l] * c2 ** -0.5 * (lever[0] * normal[c, 1] - lever[1] * normal[c, 0])
    return B @ B.T


def test_gram_of_constraints_far_from_the_root_is_the_dense_gram():
    """A stem whose first segment is 1e6 long and old (its scale e^{-beta (t - s)/2} small): the
    constraints are 1e6 from the root, where the prefix sums of C_j and D_l would cancel to
    1e-4 without the shift by their mean."""
    rng = np.random.default_rng(7)
    n = 30
    angle = np.cumsum(rng.normal(scale=0.2, size=n))
    k = np.column_stack((np.cos(angle), np.sin(angle)))
    ell = np.full(n, 0.05)
    ell[0] = 1e6
    decay = np.full(n, 1.0)
    decay[0] = 1e-18
    scale = np.sqrt(ell * decay)
    node = np.array([12, 20, 25, 30])
    normal = rng.normal(size=(4, 2))
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    C, D = rows_plane(k, ell)
    _, y, z = constraint_sums(C, D, metric_of(k, ell, decay, 0.3, 1.7), ell, np.zeros((n, 1)), node, normal)
    G = gram_block(y, z, np.arange(4), np.arange(4))
    dense = dense_gram_plane(k, ell, scale, 1.7, node, normal)
    np.testing.assert_allclose(G, dense, rtol=0, atol=1e-9 * np.abs(dense).max())


def test_the_push_out_hands_its_sums_the_constraints_sorted_by_node():
    """``constraint_sums`` (and ``rotation``) walk the constraints in the order given and
    take it to be sorted by node: every program of Simulation 2's contact steps is, working set included."""
    from stemsolver import Simulation, SolverOptions
    from stemsolver.problem.paper import simulation2

    sim = Simulation(*simulation2(7.0), SolverOptions(ds=0.05, T=6.0, scheme="rotation"))
    programs = 0
    for _ in sim.steps():
        program = sim.push_out.program
        if program is not None and len(program.node):
            programs += 1
            assert np.all(np.diff(program.node) >= 0), program.node
            assert np.all(np.diff(program.node[program.work]) >= 0)
    assert programs >= 10


@pytest.mark.parametrize("size", [1e-10, 1.0, 1e10])
def test_the_factor_of_the_passive_set_follows_columns_that_enter_and_leave_at_every_scale(size):
    """Columns entering and leaving the passive set in any order: after each change the factor is
    numpy's Cholesky factor of A on the passive columns in their order, and its solve is numpy's
    solve there (z = 0 off them); a column dependent on the passive ones (A of rank 2, a third column)
    does not enter and leaves the factor as it was."""
    rng = np.random.default_rng(9)
    m = 8
    V = rng.normal(size=(m, m))
    A = size * (V @ V.T + m * np.eye(m))
    h = size * rng.normal(size=m)
    L, order, passive = np.empty((m, m)), np.zeros(m, dtype=np.int64), []
    for change in (3, 0, 6, 1, "drop 1", 5, 7, "drop 0", 2, "drop 4", 4, "drop 2"):
        if isinstance(change, str):
            factor_drop(L, order, len(passive), int(change.split()[1]))
            del passive[int(change.split()[1])]
        else:
            assert factor_append(L, order, len(passive), A, change)
            passive.append(change)
        p = len(passive)
        assert list(order[:p]) == passive
        at = np.ix_(passive, passive)
        np.testing.assert_allclose(np.tril(L[:p, :p]), np.linalg.cholesky(A[at]), rtol=1e-10, atol=1e-10 * np.sqrt(size))
        z = np.full(m, np.nan)
        factor_solve(L, order, p, h, z)
        np.testing.assert_allclose(z[passive], np.linalg.solve(A[at], h[passive]), rtol=1e-10)
        assert not z[np.setdiff1d(np.arange(m), passive)].any()
    low = rng.normal(size=(m, 2))
    singular = size * (low @ low.T)  # rank 2: a third column depends on the first two
    assert factor_append(L, order, 0, singular, 0) and factor_append(L, order, 1, singular, 1)
    kept = L[:2, :2].copy()
    assert not factor_append(L, order, 2, singular, 5)
    np.testing.assert_array_equal(L[:2, :2], kept)
    assert list(order[:2]) == [0, 1]


@pytest.mark.parametrize("t", [1e-3, 1.0, 5.0])
@pytest.mark.parametrize("eps", [1e-7, 2.5e-5, 1e-4, 1e-3])
def test_the_verdict_on_feasibility_is_the_documented_one_at_every_scale(eps, t):
    """u_1 >= t and -u_1 + eps u_2 >= t: rows that nearly cancel.  Both are active, u = (t, 2t/eps)
    and |u|^2 = t^2 (1 + 4/eps^2), while each constraint alone needs |u|^2 = t^2 (or t^2/(1+eps^2)).
    The program is infeasible to rounding exactly when |u|^2 exceeds INFEASIBLE t^2 or about 1e12;
    otherwise mu = (G^{-1} h) solves it."""
    B = np.array([[1.0, 0.0], [-1.0, eps]])
    h = np.array([t, t])
    square = t ** 2 * (1 + 4 / eps ** 2)
    mu, feasible = least_distance(B @ B.T, h)
    expect = square <= INFEASIBLE * t ** 2 and square < 1e12
    for bound in (INFEASIBLE * t ** 2, 1e12):
        assert max(square, bound) > 1.5 * min(square, bound), "a case too near the verdict's boundary"
    assert feasible == expect
    if feasible:
        np.testing.assert_allclose(B.T @ mu, [t, 2 * t / eps], rtol=1e-14 / eps ** 2)  # cond(G) ~ 4 / eps^2


@pytest.mark.parametrize("dim", [2, 3])
def test_a_working_set_of_opposite_demands_is_infeasible(dim):
    """The tip pushed both ways along the same normal, by 0.1 each way: no omega, (B)."""
    rng = np.random.default_rng(dim)
    n = 20
    k = rng.normal(size=(n, dim)) + 1.5
    stem = Stem(k / np.linalg.norm(k, axis=1, keepdims=True), np.full(n, 0.05), 0.05)
    C, D = linearise(stem.k, stem.lengths, np.zeros(n if dim == 2 else (n, 3)))
    normal, node = np.array([np.eye(dim)[1], -np.eye(dim)[1]]), np.array([n, n])
    metric = energy_metric(stem, stem.lengths, Model())
    _, y, z = constraint_sums(C, D, metric, stem.lengths, np.zeros((n, 1 if dim == 2 else 3)), node, normal)
    work, G, mu, omega, feasible = working_set(C, D, metric, node, normal, np.array([0.1, 0.1]), y, z,
                                               np.zeros(2, dtype=bool), np.array([-0.1, -0.1]))  # Phi = -b
    assert not feasible
    assert list(work) == [0, 1] and G.shape == (2, 2)


@pytest.mark.parametrize("s", [1e-6, 1e-3, 1.0, 1e3, 1e6])
def test_a_barely_violated_constraint_is_honoured_at_every_scale(s):
    """2 u_1 >= 2 and u_1 + u_2 >= 1 + 1e-9, rows and h scaled by s (the same program): the second
    is violated by 1e-9 once the first holds, and the solution is u = (1, 1e-9), mu = ((1 - 1e-9) / 2,
    1e-9) / s.  The entering rule's tolerance is relative to the size of the column, so the
    second constraint enters at every scale."""
    B = s * np.array([[2.0, 0.0], [1.0, 1.0]])
    h = s * np.array([2.0, 1.0 + 1e-9])
    mu, feasible = least_distance(B @ B.T, h)
    assert feasible
    np.testing.assert_allclose(B.T @ mu, [1.0, 1e-9], rtol=0, atol=1e-15)
    np.testing.assert_allclose(mu * s, [(1 - 1e-9) / 2, 1e-9], rtol=0, atol=1e-14)


def test_the_rows_in_the_plane_are_the_iterate_s_nodes_and_middles_applied_by_the_cross_product():
    """In the plane the push-out's rows (``sqp.rows``) are the iterate's nodes P_j and middles M_l, (n+1, 1, 2)
    and (n, 1, 2), with no pass of their own (views of the iterate's arrays; P(t_k-)'s middles made
    when a round solves there), and ``levers`` applies them as the rows C_j n = P_j x n: against
    numpy's cumulative sums of the same turned tangents."""
    rng = np.random.default_rng(5)
    n = 15
    angle = rng.uniform(0, 2 * np.pi, size=n)
    k0 = np.column_stack((np.cos(angle), np.sin(angle)))
    ell = rng.uniform(0.5, 2.0, size=n)
    omega = rng.normal(scale=0.05, size=(n, 1))
    rest = at_rest(k0, k0[-1].copy(), ell)
    for it in (rest, iterate(k0, k0[-1].copy(), ell, omega, rest.P, rest.turns)):
        turned = omega[:, 0] * ell if it is not rest else np.zeros(n)
        middle_angle = np.cumsum(turned) - turned / 2
        k = np.column_stack((np.cos(angle + middle_angle), np.sin(angle + middle_angle)))
        nodes = np.vstack((np.zeros(2), np.cumsum(ell[:, None] * k, axis=0)))
        C, D = rows(it, ell, omega if it is not rest else np.zeros((n, 1)))
        assert C.shape == (n + 1, 1, 2) and D.shape == (n, 1, 2)
        assert np.shares_memory(C, it.P) and (it is rest or np.shares_memory(D, it.middles))
        np.testing.assert_allclose(C[:, 0], nodes, rtol=0, atol=1e-13 * ell.sum())
        np.testing.assert_allclose(D[:, 0], (nodes[1:] + nodes[:-1]) / 2, rtol=0, atol=1e-13 * ell.sum())
        node = np.array([3, 9, 15])
        normal = rng.normal(size=(3, 2))
        cross = nodes[node, 0] * normal[:, 1] - nodes[node, 1] * normal[:, 0]
        np.testing.assert_allclose(levers(C, np.zeros((1, 2)), node, normal)[:, 0], cross, rtol=0,
                                   atol=1e-13 * ell.sum())


def test_programs_with_rows_dependent_to_rounding_are_the_nnls_of_lawson_hanson():
    """Rows that are multiples of others up to 1e-6 ... 1e-16: columns that depend on the passive
    ones to rounding and are barred from entering, against scipy's NNLS on B itself."""
    verdicts = []
    for seed in range(1400):
        rng = np.random.default_rng(seed)
        m, d = rng.integers(2, 7), rng.integers(1, 4)
        B = rng.normal(size=(m, d))
        for _ in range(rng.integers(1, 3)):
            i, j = rng.integers(m, size=2)
            B[i] = B[j] * rng.choice([1.0, 2.0, 0.5, 3.0]) + rng.normal(size=d) * 10.0 ** -rng.integers(6, 17)
        h = rng.normal(size=m)
        if rng.random() < 0.5:
            h = np.round(h, 1)
        verdicts.append(check(B, h))
    assert any(verdicts) and not all(verdicts)



ROW = [1.0, 0.0]
ZERO = [0.0, 0.0]


def without_dividing_by_zero(B: np.ndarray, h: np.ndarray) -> tuple[np.ndarray, bool]:
    """least_distance(B B^T, h), failing if it divides by zero: compiled code raises
    ZeroDivisionError there, and numpy's warning is raised here for the kernels run as Python."""
    try:
        with np.errstate(divide="raise", invalid="raise"):
            return least_distance(B @ B.T, h)
    except ArithmeticError as error:  # FloatingPointError, ZeroDivisionError
        raise AssertionError(f"a division by zero on a zero row: {error}") from None


@pytest.mark.parametrize("rows, h, mu", [([ZERO], [1.0], None), ([ROW, ZERO], [1.0, 1.0], None),
                                         ([ROW, ZERO], [1.0, 0.0], [1.0, 0.0]),
                                         ([ZERO, ROW], [-1.0, 1.0], [0.0, 1.0]),
                                         ([ROW, ZERO], [1.0, -1.0], [1.0, 0.0])])
def test_a_row_that_vanishes_is_infeasible_exactly_when_its_demand_is_positive(rows, h, mu):
    """A constraint whose row is zero (nothing turns its node: the rows vanish, (B)) asks 0 >= h_c:
    the program is infeasible when h_c > 0, and otherwise that of the other rows, here u_1 >= 1
    with u = e_1 (mu 1 on that row, 0 on the zero row).  G_cc = 0 is never a divisor."""
    B, h = np.array(rows), np.array(h)
    got, feasible = without_dividing_by_zero(B, h)
    assert feasible == (mu is not None)
    if feasible:
        np.testing.assert_allclose(got, mu, rtol=0, atol=1e-15)
        np.testing.assert_allclose(B.T @ got, ROW, rtol=0, atol=1e-15)


@pytest.mark.parametrize("eps", [1e-5, 1e-3])
def test_a_row_that_vanishes_without_demand_changes_no_verdict(eps):
    """The rows u_1 >= 1 and -u_1 + eps u_2 >= 1 of the verdict's test (infeasible to rounding at
    eps = 1e-5 by the ratio of |u|^2 = 1 + 4/eps^2 to that of one constraint alone, feasible at
    1e-3), and a zero row that asks 0 >= 0 besides: the same verdict and multipliers as without it,
    mu 0 on that row."""
    B = np.array([[1.0, 0.0], [-1.0, eps]])
    h = np.array([1.0, 1.0])
    mu, feasible = least_distance(B @ B.T, h)
    assert feasible == (eps > 1e-4)
    more, also = without_dividing_by_zero(np.vstack((B, ZERO)), np.append(h, 0.0))
    assert also == feasible
    if feasible:
        np.testing.assert_allclose(more, np.append(mu, 0.0), rtol=1e-12, atol=0)
