"""The push-out's O(n) pieces against their dense definitions: Gram matrix, displacement, working set."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import stemsolver.pushout as pushout
from pipeline.study import load_scene
from stemsolver import simulate
from stemsolver.geometry import cross
from stemsolver.model import Model
from stemsolver.dual import (constraint_gram, constraint_rows, least_distance, normal_displacement,
                             node_reaction, omega_from_mu, working_set)
from stemsolver.stem import Stem


def random_state(dim, n=120, m=25, seed=0):
    rng = np.random.default_rng(seed)
    k = rng.normal(size=(n, dim)) + 2.0
    k /= np.linalg.norm(k, axis=1, keepdims=True)
    stem = Stem(k, np.full(n, 0.02), 0.02)
    cand = np.sort(rng.choice(np.arange(1, n + 1), m, replace=False))
    normal = rng.normal(size=(m, dim))
    return stem, stem.nodes(), cand, normal / np.linalg.norm(normal, axis=1, keepdims=True), rng


@pytest.mark.parametrize("dim", [2, 3])
def test_gram_by_prefix_sums_is_the_dense_gram(dim):
    stem, nodes, cand, normal, _ = random_state(dim)
    model = Model(beta=2.0, c1=0.3, c2=1.7)
    rows = constraint_rows(stem, model, nodes, cand, normal).reshape(len(cand), -1)
    dense = rows @ rows.T
    assert np.allclose(constraint_gram(stem, model, nodes, cand, normal), dense, rtol=1e-12, atol=1e-12 * dense.max())


@pytest.mark.parametrize("dim", [2, 3])
def test_displacement_by_prefix_sums_is_the_sum_over_segments(dim):
    """(gomdef): the first-order move of P_j along n_j is sum_{l<j} ell_l omega_l . ((P_j - M_l) x n_j)."""
    stem, nodes, cand, normal, rng = random_state(dim)
    omega = rng.normal(size=stem.n if dim == 2 else (stem.n, 3))
    mid = stem.midpoints(nodes)
    direct = []
    for j, n_j in zip(cand, normal):
        lever = cross(nodes[j] - mid[:j], n_j)
        direct.append(np.sum(stem.lengths[:j] * (omega[:j] * lever if dim == 2 else np.sum(omega[:j] * lever, axis=1))))
    assert np.allclose(normal_displacement(stem, nodes, omega, cand, normal), direct, rtol=1e-11, atol=1e-13)


def test_working_set_solves_the_program_on_all_candidates():
    """KKT on every candidate: the working-set omega is the full LDP's omega."""
    scene, model, base = load_scene("simulation2")
    checked = []

    def both(stem, model, nodes, cand, phi, normal, at):
        work, gram, mu = working_set(stem, model, nodes, cand, phi, normal, at)
        full = least_distance(constraint_gram(stem, model, nodes, at[cand] + 1, normal[cand]), -phi[cand])
        assert (mu is None) == (full is None)
        if mu is not None:
            wa, wb = (omega_from_mu(stem, model, nodes, *node_reaction(stem.n, at[c], x, normal[c]))
                      for c, x in ((work, mu), (cand, full)))
            assert np.abs(wa - wb).max() <= 1e-8 * np.abs(wb).max()
            checked.append((len(work), len(cand)))
        return work, gram, mu

    pushout.working_set, original = both, working_set
    try:
        simulate(scene, model, dataclasses.replace(base, ds=0.02, T=3.0))
    finally:
        pushout.working_set = original
    sizes = np.array(checked)
    assert len(sizes) > 20 and sizes[:, 0].mean() < sizes[:, 1].mean()
