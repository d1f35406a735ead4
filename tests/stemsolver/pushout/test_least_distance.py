"""The least-distance program of the push-out, solved in the kernel (``stemsolver.pushout.dual.least_distance``).

min |u|^2 / 2 s.t. B u >= h, given only G = B B^T, against the oracle of
Lawson-Hanson's reduction solved by scipy's NNLS on B itself: the NNLS
min |E w - f|, w >= 0, E = [B^T; h^T], f = e_last, whose residual r gives
u = -r_top / r_last, and which is infeasible when r vanishes.  Compared are u
(unique; mu need not be when rows are dependent), the KKT conditions of mu on B
(mu >= 0, B u >= h, mu (B u - h) = 0 with u = B^T mu) and the verdict on
feasibility, on random problems and degenerate ones: rank-deficient B, duplicated
and collinear rows, zero rows, exact ties, infeasible programs; from no first
passive set and from any (the push-out starts each program from the last one's
active set).
"""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import nnls

from stemsolver.pushout.dual import least_distance


def oracle(B: np.ndarray, h: np.ndarray) -> np.ndarray | None:
    """u of the LDP by scipy's NNLS on [B^T; h^T] (None if infeasible)."""
    E = np.vstack((B.T, h[None, :]))
    f = np.zeros(len(E))
    f[-1] = 1.0
    w, _ = nnls(E, f, maxiter=50 * len(h) + 50)
    r = E @ w - f
    if np.linalg.norm(r) <= 1e-10:
        return None
    return -r[:-1] / r[-1]


def check(B: np.ndarray, h: np.ndarray, atol: float = 1e-8, start: np.ndarray | None = None) -> bool:
    """The kernel's mu (from the first passive set ``start``, flags) against the oracle; returns whether
    the program was feasible."""
    mu, feasible = least_distance(B @ B.T, h) if start is None else least_distance(B @ B.T, h, start)
    expected = oracle(B, h)
    assert feasible == (expected is not None)
    if not feasible:
        return False
    u = B.T @ mu
    scale = max(1.0, np.abs(h).max(), np.abs(expected).max())
    np.testing.assert_allclose(u, expected, rtol=0, atol=atol * scale)
    slack = B @ u - h
    assert mu.min() >= 0
    assert slack.min() >= -atol * scale, "infeasible"
    assert np.abs(mu * slack).max() <= atol * scale * max(1.0, mu.max()), "not complementary"
    return True


@st.composite
def problems(draw):
    """B (m, d) of rank <= d with duplicated, collinear and zero rows, and h."""
    seed = draw(st.integers(0, 2 ** 32 - 1))
    rng = np.random.default_rng(seed)
    m, d, rank = draw(st.integers(1, 12)), draw(st.integers(1, 8)), draw(st.integers(1, 8))
    B = rng.normal(size=(m, min(rank, d))) @ rng.normal(size=(min(rank, d), d))
    for _ in range(draw(st.integers(0, 3))):
        i, j = rng.integers(m, size=2)
        kind = draw(st.sampled_from(["duplicate", "collinear", "zero"]))
        B[i] = B[j] if kind == "duplicate" else (rng.uniform(0.1, 3) * B[j] if kind == "collinear" else 0.0)
    h = rng.normal(size=m)
    if draw(st.booleans()):
        h = np.round(h, 1)  # exact ties between constraints
    return B, h


@settings(max_examples=400, deadline=None, database=None, derandomize=True)
@given(problems())
def test_least_distance_is_the_nnls_of_lawson_hanson(problem):
    check(*problem)


@settings(max_examples=400, deadline=None, database=None, derandomize=True)
@given(problems(), st.integers(0, 2 ** 32 - 1))
def test_from_any_first_passive_set_the_program_is_the_same(problem, seed):
    """A start of any columns (dependent ones, ones with mu = 0 at the solution, none, all) reaches the
    oracle's u and the same verdict."""
    B, h = problem
    start = np.random.default_rng(seed).random(len(h)) < 0.5
    check(B, h, start=start)
    check(B, h, start=np.ones(len(h), dtype=bool))


def test_random_feasible_and_infeasible_programs():
    rng = np.random.default_rng(3)
    verdicts = [check(rng.normal(size=(m, d)), rng.normal(size=m)) for m in range(1, 15) for d in (2, 3, 6, 20)]
    assert any(verdicts) and not all(verdicts)


def test_duplicated_rows_share_the_mass_of_one():
    B = np.array([[1.0, 0.5], [1.0, 0.5], [0.0, 1.0]])
    assert check(B, np.array([1.0, 1.0, -1.0]))


def test_opposite_rows_with_a_gap_are_infeasible():
    """x >= 1 and -x >= 0: no u; a zero row with h > 0 too."""
    mu, feasible = least_distance(np.array([[1.0, -1.0], [-1.0, 1.0]]), np.array([1.0, 0.0]))
    assert not feasible
    assert not least_distance(np.zeros((1, 1)), np.array([1.0]))[1]
    assert check(np.zeros((2, 3)), np.array([0.0, -1.0]))


@pytest.mark.parametrize("angle", [1e-3, 1e-5, 1e-7])
def test_nearly_collinear_rows_of_a_concave_corner(angle):
    """Two boundaries meeting at a small angle: rows nearly dependent, both violated."""
    B = np.array([[1.0, 0.0], [np.cos(angle), np.sin(angle)]]) * 0.3
    assert check(B, np.array([0.01, 0.01]), atol=1e-8)


def test_no_violated_constraint_gives_mu_zero():
    mu, feasible = least_distance(np.eye(3), -np.ones(3))
    assert feasible and not mu.any()


@pytest.mark.parametrize("rounding", [1e-20, -1e-20])
def test_a_vanished_row_with_a_gram_of_rounding_never_enters(rounding):
    """A row that vanishes with h = 0 (0 >= 0: a node whose lever and normal cancel, as where a straight
    stem meets a ball head on) has G_cc = 0, while its products with the others come out as rounding,
    so its gradient h_c - (G w)_c may be a positive rounding: it never enters (its scaled gradient would
    divide by zero), and the program is that of the other row alone."""
    G = np.array([[1.0, rounding], [rounding, 0.0]])
    mu, feasible = least_distance(G, np.array([1.0, 0.0]))
    assert feasible
    assert mu[1] == 0.0
    assert mu[0] == pytest.approx(1.0, rel=1e-15)  # h / G_00 for one row: w = 1/2, mu = w / (1 - h w)
