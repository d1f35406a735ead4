"""The regular step of each scheme, one compiled call (``regular_advance``), against the same step composed
from its parts in Python: Psi by the growth field at each state the scheme freezes it at
(``GrowthField.evaluate``, with clinging's query), the rotation kernel of (41) or, for ``euler``, scipy's
``cumulative_trapezoid`` and numpy's cross product, and growth (Pex) by ``Stem.grow``.

The compositions are the scheme definitions of :mod:`stemsolver.regular.schemes`: ``rotation`` turns by
Psi at the start; ``midpoint`` by Psi at the state a ``rotation`` half step reaches; ``strang`` is two
``midpoint`` steps, to the middle of the step and to its end.  The compiled step must give the same
tangents to the last bit, and count the same points where grad psi was evaluated."""
from __future__ import annotations

import copy
import time

import numpy as np
import pytest
from scipy.integrate import cumulative_trapezoid

from stemsolver import Clinging, Disc, Model
from stemsolver.problem.stem import Stem
from stemsolver.regular.forces import GrowthField
from stemsolver.regular.schemes import GRID_SLOTS, make_scheme, rotation_step
from stemsolver.shapes.field import DistanceField

VINE = Model(beta=2.0, kappa=1.0, clinging=Clinging(7.0, 0.05))
DT = 0.013  # a step that is no multiple of ds: the tip segment changes length and a segment is born


def bent_stem(dim: int, n: int = 40) -> Stem:
    """A curved stem of n segments of ds = 0.025 (the tip one 0.6 ds) beside a disc (ball) within
    delta0 of some of its middles (of the first of them for n = 2)."""
    ds = 0.025
    h = np.full(n, ds)
    h[-1] = 0.6 * ds
    angle = 0.3 * np.sin(np.linspace(0.0, 3.0, n))
    if dim == 2:
        k = np.column_stack((np.sin(angle), np.cos(angle)))
    else:
        k = np.column_stack((np.sin(angle), 0.2 * np.cos(angle), np.cos(angle)))
        k /= np.linalg.norm(k, axis=1, keepdims=True)
    return Stem(k, h, ds)


def field(dim: int, n: int = 40) -> GrowthField:
    centre = (0.33, 0.1, 0.6) if n > 2 else (0.27, 0.0, 0.0)  # beside the middles, of the first for n = 2
    centre = centre[::2] if dim == 2 else centre
    return GrowthField(VINE, frozenset({"gravity", "clinging"}), DistanceField((Disc(centre, 0.25),)), dim)


def lie(stem: Stem, state: Stem, growth: GrowthField, dt: float) -> None:
    """k <- R[dt I] k with Psi at ``state``, by the rotation kernel, as the ``rotation`` scheme turns."""
    stem.k, stem.k_ext = growth.evaluate(state, rotation_step, stem.k, stem.k_ext, float(dt))


def midpoint(stem: Stem, growth: GrowthField, t: float) -> None:
    half = copy.copy(stem)
    lie(half, half, growth, (stem.t + t) / 2 - stem.t)
    half.grow((stem.t + t) / 2)
    lie(stem, half, growth, t - stem.t)
    stem.grow(t)


def composed(name: str, stem: Stem, growth: GrowthField, t: float) -> None:
    """The scheme's step of ``stem`` to t, composed from its parts in Python."""
    if name == "rotation":
        lie(stem, stem, growth, t - stem.t)
        stem.grow(t)
    elif name == "midpoint":
        midpoint(stem, growth, t)
    elif name == "strang":
        midpoint(stem, growth, (stem.t + t) / 2)
        midpoint(stem, growth, t)
    else:  # euler: trapezoids of Psi between the middles, rectangles at the ends, k + dt I x k
        weighted = growth.weighted(stem)
        psi = weighted / (stem.h if stem.dim == 2 else stem.h[:, None])
        sigma = stem.sigma
        inner = cumulative_trapezoid(psi, x=sigma, axis=0, initial=0) + psi[0] * sigma[0]
        total = inner[-1] + psi[-1] * (stem.t - sigma[-1])
        dt = t - stem.t
        if stem.dim == 2:
            stem.k = stem.k + (dt * inner)[:, None] * np.column_stack((-stem.k[:, 1], stem.k[:, 0]))
            stem.k_ext = stem.k_ext + dt * total * np.array([-stem.k_ext[1], stem.k_ext[0]])
        else:
            stem.k = stem.k + np.cross(dt * inner, stem.k)
            stem.k_ext = stem.k_ext + np.cross(dt * total, stem.k_ext)
        stem.grow(t)


@pytest.mark.parametrize("n", [40, 2, 120])
@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("name", ["rotation", "midpoint", "strang", "euler"])
def test_the_compiled_regular_step_is_the_scheme_composed_from_its_parts(name, dim, n):
    """Also for a stem of two segments, whose tip segment is shorter than its first, and for one of 120 whose
    upper blocks of middles are beyond delta0 of the disc (the queries evaluate none of them)."""
    compiled, by_parts = bent_stem(dim, n), bent_stem(dim, n)
    fast, slow = field(dim, n), field(dim, n)
    t = compiled.t + DT
    for _ in range(3):  # three steps: the clinging queries' bounds carry from one to the next
        make_scheme(name).advance(compiled, fast, t)
        composed(name, by_parts, slow, t)
        np.testing.assert_array_equal(compiled.k, by_parts.k)
        np.testing.assert_array_equal(compiled.k_ext, by_parts.k_ext)
        np.testing.assert_array_equal(compiled.h, by_parts.h)
        assert compiled.t == by_parts.t == t
        t += DT
    assert fast.work.psi_evaluations == slow.work.psi_evaluations > 0, "clinging near the disc"
    np.testing.assert_array_equal(fast.field.evaluations, slow.field.evaluations)  # the same queries, within delta0
    assert len(compiled.h) > n, "segments were born"


@pytest.mark.parametrize("name", ["rotation", "midpoint", "strang", "euler"])
def test_the_regular_step_times_its_queries_and_its_psi_steps_within_its_call(name):
    """The kernel's clock (that of ``time.perf_counter``) times each clinging query and each Psi step of the
    step: both positive, and together within the wall time of the call."""
    stem, growth = bent_stem(2), field(2)
    clock = time.perf_counter()
    make_scheme(name).advance(stem, growth, stem.t + DT)
    wall = time.perf_counter() - clock
    seconds = growth.work.effect_seconds
    assert seconds["clinging"] > 0 and seconds["gravity"] > 0
    assert seconds["clinging"] + seconds["gravity"] < wall


@pytest.mark.parametrize("name", ["rotation", "midpoint", "strang", "euler"])
def test_without_gravity_and_clinging_the_regular_step_only_grows(name):
    """No Psi at all: no grid of a state inside the step is made (every slot is the start's), the tangents
    are turned by nothing, and nothing is counted."""
    stem, free = bent_stem(2), bent_stem(2)
    growth = GrowthField(Model(beta=2.0, kappa=1.0), frozenset(), DistanceField(()), 2)
    grids = make_scheme(name).grids(stem, growth, stem.t + DT)
    assert len(grids) == GRID_SLOTS and all(grid is grids[0] for grid in grids)
    make_scheme(name).advance(stem, growth, stem.t + DT)
    free.grow(free.t + DT)
    np.testing.assert_array_equal(stem.k, free.k)
    np.testing.assert_array_equal(stem.k_ext, free.k_ext)
    assert growth.work.psi_evaluations == 0 and growth.work.effect_seconds == {"gravity": 0.0, "clinging": 0.0}


@pytest.mark.parametrize("name", ["rotation", "midpoint", "strang"])
def test_the_grids_of_a_step_are_those_of_the_states_psi_is_frozen_at(name):
    """The slots hold (ell, e^{-beta age}) of the start, the stem's own, and of each time ``frozen`` names, as a
    stem grown to that time has them, the unused slots the start's."""
    stem, growth = bent_stem(2), field(2)
    scheme = make_scheme(name)
    grids = scheme.grids(stem, growth, stem.t + DT)
    times = scheme.frozen(stem.t, stem.t + DT)
    assert len(grids) == GRID_SLOTS and len(times) == {"rotation": 0, "midpoint": 1, "strang": 3}[name]
    assert grids[0][0] is stem.lengths and grids[0][1] is stem.decay(VINE.beta)
    for (lengths, decay), time_ in zip(grids[1:], times):
        grown = copy.deepcopy(stem)
        grown.grow(time_)
        np.testing.assert_array_equal(lengths, grown.lengths)
        np.testing.assert_array_equal(decay, grown.decay(VINE.beta))
    assert all(grid is grids[0] for grid in grids[1 + len(times):])
