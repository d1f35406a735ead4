"""The growth field's bookkeeping (``stemsolver.regular.forces.GrowthField``, counting into its
``stemsolver.work.Work``): clinging only when it is an effect of the run, ``psi_evaluations`` the
number of midpoints within delta0 of an obstacle summed over the calls, and each effect's
``effect_seconds`` the sum of the time spent in it (a clock that ticks one second a reading makes
the sums exact)."""
from __future__ import annotations

import numpy as np
import pytest

from stemsolver import Clinging, Disc, Model
from stemsolver.regular import forces
from stemsolver.shapes.field import DistanceField
from stemsolver.regular.forces import GrowthField
from stemsolver.problem.stem import Stem

from tests.stemsolver.ticking import Clock

VINE = Model(beta=2.0, kappa=1.0, clinging=Clinging(7.0, 0.05))
DISC = Disc((0.3, 0.5), 0.27)


def stem() -> Stem:
    s = np.linspace(0.0, 1.0, 51)
    k = np.column_stack((np.full(50, 0.0), np.ones(50)))
    return Stem(k, np.diff(s), 0.02)


def near_midpoints(s: Stem) -> int:
    mid = s.midpoints()
    return int((DISC.sdist(mid)[0] < VINE.clinging.delta0).sum())


class Spy(DistanceField):
    """A distance field that counts its clinging queries and keeps, for each, how many middles the bounds
    it was given remember (None: no bounds)."""

    def __init__(self, obstacles):
        super().__init__(obstacles)
        self.queries = 0
        self.remembered = []

    def at_middles(self, k, ell, margin, bounds=None):
        self.queries += 1
        self.remembered.append(None if bounds is None else len(bounds.middles))
        return super().at_middles(k, ell, margin, bounds)


def test_clinging_is_computed_only_when_it_is_an_effect_of_the_run():
    s = stem()
    field = Spy((DISC,))
    gravity_only = GrowthField(VINE, frozenset({"gravity"}), field, 2)
    assert gravity_only.clinging is None
    expected = VINE.kappa * -s.k[:, 0] * np.exp(-VINE.beta * s.age) * s.lengths  # kappa (k x e2) e^{-beta age} ell
    np.testing.assert_allclose(gravity_only.weighted(s), expected, atol=1e-15)
    assert field.queries == 0 and gravity_only.work.psi_evaluations == 0
    GrowthField(VINE, frozenset({"gravity", "clinging"}), field, 2).weighted(s)
    assert field.queries == 1


def test_psi_evaluations_count_the_midpoints_near_an_obstacle_over_every_call():
    s = stem()
    field = GrowthField(VINE, frozenset({"gravity", "clinging"}), DistanceField((DISC,)), 2)
    near = near_midpoints(s)
    assert 0 < near < s.n
    for calls in (1, 2, 3):
        field.weighted(s)
        assert field.work.psi_evaluations == calls * near


@pytest.mark.parametrize("effects", [{"gravity"}, {"gravity", "clinging"}, {"clinging"}])
def test_the_seconds_of_each_effect_add_up_over_the_calls(effects, monkeypatch):
    monkeypatch.setattr(forces, "time", Clock())
    field = GrowthField(VINE, frozenset(effects), DistanceField((DISC,)), 2)
    assert field.work.effect_seconds == {"gravity": 0.0, "clinging": 0.0}
    s = stem()
    for calls in (1, 2, 3):
        field.weighted(s)
        assert field.work.effect_seconds == {effect: (calls if effect in effects else 0.0) for effect in ("gravity", "clinging")}
    # the field's own work (none given) is that of the run's effects and reports their seconds among its phases
    assert field.work.effects == frozenset(effects)
    assert field.work.phase_seconds() == {"regular": 0.0, "pushout": 0.0, **{effect: 3.0 for effect in effects}}


def test_clinging_s_query_starts_from_the_bounds_its_last_query_left():
    """The growth field gives each clinging query the bounds its last query left (the middles of the
    stem it was made at), none before the first; Psi is that of a field without them."""
    s = stem()
    carried = GrowthField(VINE, frozenset({"gravity", "clinging"}), Spy((DISC,)), 2)
    carried.weighted(s)
    turned = s.with_tangents(np.column_stack((np.full(s.n, -1e-4), np.ones(s.n))))
    fresh = GrowthField(VINE, frozenset({"gravity", "clinging"}), DistanceField((DISC,)), 2)
    np.testing.assert_array_equal(carried.weighted(turned), fresh.weighted(turned))
    assert carried.field.remembered == [0, s.n]


def test_a_stem_of_one_segment_clings():
    """Psi ell of a single segment (along e2, its middle at 0.03 from a disc on its right) is its clinging
    term: grad psi x k of (PSD2) with grad psi = gamma e^{-d} n (Section 7), n = -e1, times e^{-beta age}
    ell; gravity's kappa (k x e2) vanishes along e2."""
    s = Stem(np.array([[0.0, 1.0]]), np.array([0.02]), 0.02)
    field = GrowthField(VINE, frozenset({"gravity", "clinging"}), DistanceField((Disc((0.3, 0.01), 0.27),)), 2)
    gamma, beta = VINE.clinging.gamma, VINE.beta
    expected = -gamma * np.exp(-0.03) * np.exp(-beta * 0.01) * 0.02
    np.testing.assert_allclose(field.weighted(s), [expected], rtol=1e-14)
    assert field.work.psi_evaluations == 1
