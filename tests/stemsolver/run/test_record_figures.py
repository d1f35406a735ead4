"""The figures of a step's record, computed by the solver in one compiled pass, against their
definitions: ||omega||_L2 and _Linf (59) over the grown part, the mass of mu_k (mubo), the
drift of |k| and the length of the polygon, in the plane and in space."""
from __future__ import annotations

import numpy as np
import pytest

from stemsolver import SolverOptions, simulate
from stemsolver.problem.paper import simulation2


@pytest.mark.parametrize("dim", [2, 3])
def test_record_figures_are_their_definitions(dim):
    run = simulate(*simulation2(7.0, dim=dim), SolverOptions(ds=0.05, T=3.0, scheme="rotation"))
    pushed = [rec for rec in run.records if rec.mu.size]
    assert pushed, "no push-out in the run"
    for rec in run.records:
        ell = np.linalg.norm(np.diff(rec.P, axis=0), axis=1)
        size = np.abs(rec.omega) if rec.omega.ndim == 1 else np.linalg.norm(rec.omega, axis=1)
        assert rec.omega_L2 == pytest.approx(np.sqrt(np.sum(size ** 2 * ell)), rel=1e-12, abs=1e-300)
        assert rec.omega_Linf == pytest.approx(size.max(initial=0.0), rel=1e-12, abs=1e-300)
        assert rec.mu_mass == pytest.approx(rec.mu.sum(), rel=1e-12, abs=1e-300)
        assert rec.length == pytest.approx(ell.sum(), rel=1e-12)
        assert np.all(rec.mu >= 0) and np.all(np.diff(rec.chi) > 0) and rec.mu.shape == rec.chi.shape
    assert max(rec.omega_Linf for rec in pushed) > 0


@pytest.mark.parametrize("d", [2, 3])
def test_the_record_s_pass_gives_numpy_s_figures_of_its_inputs(d):
    """``figures`` against numpy on inputs made up for it: the nodes P from P_0 = 0, the contact set chi (the
    nodes 1..n with Phi <= tol, one of them exactly at tol, and the nodes 0..n with a mass) and mu there,
    ||omega|| in L2 with the lengths and in Linf, the mass, max | |k| - 1 | over tangents of norms 0.9-1.1, the
    polygon's length, the segment middles when asked for (bitwise those of ``segment_middles``), and whether every
    entry of k is finite (a NaN or an infinity in any coordinate of the first,
    a middle or the last tangent makes it false, whether the pass makes the nodes or is given them); with
    no push-out (no Phi, no masses) chi is empty."""
    from stemsolver.geometry.vectors import nodes_and_middles, segment_middles
    from stemsolver.run.solver import figures

    rng = np.random.default_rng(d)
    n, r, tol = 40, 1 if d == 2 else 3, 1e-4
    k = rng.normal(size=(n, d))
    k *= (rng.uniform(0.9, 1.1, n) / np.linalg.norm(k, axis=1))[:, None]
    lengths, omega = rng.uniform(0.01, 0.03, n), rng.normal(size=(n, r))
    phi = rng.uniform(-1e-4, 1e-3, n)
    phi[5] = tol
    mass = np.zeros(n + 1)
    mass[[0, 7, 12]] = [0.5, 0.2, 0.1]
    none = np.empty((0, d))
    P, chi, mu, omega_L2, omega_Linf, mu_mass, drift, length, finite, M = figures(k, lengths, omega, phi, mass, tol,
                                                                                  True, none, none)
    nodes = np.vstack((np.zeros(d), np.cumsum(lengths[:, None] * k, axis=0)))
    np.testing.assert_allclose(P, nodes, rtol=0, atol=1e-14)
    np.testing.assert_array_equal(M, segment_middles(k, lengths))  # the next clinging query's points, to the bit
    expected = np.flatnonzero(np.concatenate(([False], phi <= tol)) | (mass > 0))
    assert 5 + 1 in expected and 0 in expected
    np.testing.assert_array_equal(chi, expected)
    np.testing.assert_array_equal(mu, mass[expected])
    size = np.linalg.norm(omega, axis=1)
    assert omega_L2 == pytest.approx(np.sqrt(np.sum(size ** 2 * lengths)), rel=1e-13)
    assert omega_Linf == pytest.approx(size.max(), rel=1e-13) and mu_mass == pytest.approx(mass.sum(), rel=1e-15)
    assert drift == pytest.approx(np.abs(np.linalg.norm(k, axis=1) - 1).max(), rel=1e-12)
    assert length == pytest.approx(np.linalg.norm(np.diff(nodes, axis=0), axis=1).sum(), rel=1e-13)
    assert finite
    for q in range(d):
        for value in (np.nan, np.inf, -np.inf):
            for segment in (0, 13, n - 1):
                broken = k.copy()
                broken[segment, q] = value
                assert not figures(broken, lengths, omega, phi, mass, tol, False, none, none)[-2]
                assert not figures(broken, lengths, omega, phi, mass, tol, False,
                                   *nodes_and_middles(broken, lengths, True))[-2]
    _, chi, mu, *_, empty = figures(k, lengths, omega, np.zeros(0), np.zeros(0), tol, False, none, none)
    assert chi.size == 0 and mu.size == 0 and empty.shape == (0, d)  # without clinging no middles
    _, chi, mu, *_ = figures(k[:1], lengths[:1], omega[:1], np.zeros(1), np.zeros(2), tol, False, none, none)  # one, touching
    assert chi.tolist() == [1] and mu.tolist() == [0.0]


@pytest.mark.parametrize("d", [2, 3])
def test_the_record_s_pass_given_the_iterate_s_nodes_gives_the_same_figures(d):
    """Given the nodes and middles of k (as the push-out's last iterate makes them), ``figures`` keeps those
    arrays and gives, to the bit, the figures it gives when it makes them; given the nodes alone and asked for
    the middles (an iterate in space makes none), it makes both, and not asked for them it gives none."""
    from stemsolver.geometry.vectors import nodes_and_middles
    from stemsolver.run.solver import figures

    rng = np.random.default_rng(10 + d)
    n, r, tol = 30, 1 if d == 2 else 3, 1e-4
    k = rng.normal(size=(n, d))
    k /= np.linalg.norm(k, axis=1)[:, None]
    lengths, omega, phi = rng.uniform(0.01, 0.03, n), rng.normal(size=(n, r)), rng.uniform(-1e-4, 1e-3, n)
    mass = np.where(rng.uniform(size=n + 1) < 0.3, rng.uniform(size=n + 1), 0.0)
    none = np.empty((0, d))
    made = figures(k, lengths, omega, phi, mass, tol, True, none, none)
    P, M = nodes_and_middles(k, lengths, True)
    given = figures(k, lengths, omega, phi, mass, tol, True, P, M)
    assert given[0] is P and given[-1] is M
    for a, b in zip(made, given):
        np.testing.assert_array_equal(a, b)
    nodes_only = figures(k, lengths, omega, phi, mass, tol, True, P, none)
    np.testing.assert_array_equal(nodes_only[0], P)
    np.testing.assert_array_equal(nodes_only[-1], M)
    assert figures(k, lengths, omega, phi, mass, tol, False, P, M)[-1].shape == (0, d)
