"""Finite elongation alpha: the lengths (dL), (L), (PP) over time, and initial stems that keep their shape.

With finite alpha a cell born at time s is (1 - e^{-alpha (t - s)}) ds long at time
t (dL), so the stem grown during [0, t] is L(t) = t - (1 - e^{-alpha t}) / alpha
long (L).  The initial curve is the physical stem: built on the grid, its (PP)
positions must follow the given curve, and the segments born during [0, t0] with
L(t0) = its length.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from stemsolver import CurveStem, SolverOptions, simulate

from stemsolver.problem.paper import simulation1, simulation2
from stemsolver.problem.stem import decay_of, grid_at, grids_at

ALPHA = 2.0


def total_length(t: float, alpha: float) -> float:
    """(L), written out."""
    return t - (1 - np.exp(-alpha * t)) / alpha


def segment_lengths(t: float, ds: float, alpha: float) -> np.ndarray:
    """(dL) integrated over each cell range [i ds, min((i + 1) ds, t)] of the grown part, written out."""
    a = np.arange(0.0, t, ds)
    b = np.minimum(a + ds, t)
    return (b - a) - (np.exp(-alpha * (t - b)) - np.exp(-alpha * (t - a))) / alpha


@pytest.mark.parametrize("ds", [0.02, 0.01])
def test_the_initial_parabola_is_the_physical_stem(ds):
    """Simulation 1's x = 1 - (y - 1)^2 with alpha = 2: tip at (1, 1), length 1.4789 (the curve's),
    every node on the curve to O(ds^2)."""
    scene, model = simulation1(1.2)
    run = simulate(scene, dataclasses.replace(model, alpha=ALPHA), SolverOptions(ds=ds, T=2.1))
    P0 = run.records[0].P
    length = 0.5 * (np.sqrt(5.0) + np.arcsinh(2.0) / 2)  # int_0^1 (1 + 4 (y - 1)^2)^{1/2} dy
    assert run.records[0].length == pytest.approx(length, abs=1e-9)  # the curve is sampled at 20001 points
    np.testing.assert_allclose(P0[-1], (1.0, 1.0), atol=0.2 * ds ** 2)
    off_curve = np.abs(P0[:, 0] - (1 - (P0[:, 1] - 1) ** 2))
    assert off_curve.max() <= 0.5 * ds ** 2
    t0 = run.records[0].t
    assert total_length(t0, ALPHA) == pytest.approx(length, abs=1e-9)


@pytest.mark.parametrize("scene_model", ["simulation1", "simulation2"])
def test_lengths_follow_dL_and_L_at_every_step(scene_model):
    """Each segment is as long as (dL) says and the stem as (L) says, at every step, with contact."""
    scene, model = simulation1(1.2) if scene_model == "simulation1" else simulation2(7.0)
    ds = 0.02
    run = simulate(scene, dataclasses.replace(model, alpha=ALPHA), SolverOptions(ds=ds, T=4.0))
    assert run.summary.status == "completed"
    assert max(rec.mu_mass for rec in run.records) > 0, "the stem touches an obstacle"
    for rec in run.records:
        ell = np.linalg.norm(np.diff(rec.P, axis=0), axis=1)
        np.testing.assert_allclose(ell, segment_lengths(rec.t, ds, ALPHA), rtol=0, atol=1e-13)
        assert rec.length == pytest.approx(total_length(rec.t, ALPHA), abs=1e-12)
    assert run.records[-1].length < run.records[-1].t - 0.4  # (L) falls 1/alpha behind t


def test_a_space_curve_keeps_its_shape_and_length():
    """A helix with alpha = 3 in space: the built nodes lie on the helix, its length is the helix's."""
    def helix(u):
        return np.stack((0.3 * np.sin(u), 0.3 * (1 - np.cos(u)), 0.6 * u), axis=1)

    ds, alpha = 0.02, 3.0
    stem = CurveStem(helix, 0.0, 2.5)
    k, h = stem.discretize(ds, alpha)
    t0 = stem.birth_time(alpha)
    ell = segment_lengths(t0, ds, alpha)
    nodes = np.concatenate((np.zeros((1, 3)), np.cumsum(ell[:, None] * k, axis=0)))
    length = 2.5 * np.hypot(0.3, 0.6)
    assert ell.sum() == pytest.approx(length, rel=1e-9)
    u = nodes[:, 2] / 0.6  # the helix parameter of each node's height
    np.testing.assert_allclose(nodes, helix(u), atol=ds ** 2)


@pytest.mark.parametrize("alpha", [np.inf, 2.0])
def test_a_block_s_grids_are_the_grids_of_its_times_to_the_last_bit(alpha):
    """``grids_at`` makes the grids of a block of times at once (the schedule of ``Simulation.block``): each is
    ``grid_at`` of its time, h, ages and lengths ell to the last bit, whether the tip segment is whole or short,
    and ``decay_of`` is numpy's e^{-beta age} of them."""
    ds = 0.01
    times = np.array([0.3, 0.3 + ds / 3, 0.31, 0.5 - 1e-12, 0.5, 1.234567, 2.0])
    h, age, lengths, offsets = grids_at(times, ds, alpha)
    for g, t in enumerate(times):
        grid, part = grid_at(t, ds, alpha), slice(offsets[g], offsets[g + 1])
        for name, values in (("h", h), ("age", age), ("lengths", lengths)):
            np.testing.assert_array_equal(values[part], getattr(grid, name), err_msg=f"{name} at t = {t}")
    np.testing.assert_array_equal(decay_of(age, 3.0), np.exp(-3.0 * age))
