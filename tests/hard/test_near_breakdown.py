"""Near breakdown: the disc of ``hard/breakdown`` moved off the stem's axis by an offset eps.

A vertical stem of length L whose tip is at depth E in a disc of radius r centred
eps off its axis needs, to first order, the push-out (410)
omega(s) = lambda e^{-beta (L - s)} (L - s), a turn int omega = lambda I1 at the tip
and a lateral move lambda I2 = E (r - E) / eps, with I_k = int_0^L u^k e^{-beta u} du:
the rotation per unit depth is (r - E) I1 / (I2 eps), about 0.78 / eps here.  The
solver declares (B) when that exceeds ``breakdown_rate`` (1000), so the threshold is
eps* = 7.8e-4 whatever ds and however deep the grid happens to step into the disc.
The diagnosis's row norm is that of the tip's row in the energy's metric,
|a|_{D^-1} = I2^(1/2) eps / (r - E) (the outer normal's x component is eps / (r - E)).
"""
from __future__ import annotations

import re

import numpy as np
import pytest
from scipy.integrate import quad

from stemsolver import simulate

from tests.hard.conftest import assert_first_push_out_ends_on_the_boundary, check_run, hard_case

pytestmark = pytest.mark.filterwarnings("error")
BETA, RADIUS = 0.5, 0.5


def moments(L: float) -> tuple[float, float]:
    """I1, I2 by quadrature."""
    return tuple(quad(lambda u: u ** k * np.exp(-BETA * u), 0, L)[0] for k in (1, 2))


def rotation_per_depth(L: float, E: float, eps: float) -> float:
    """(r - E) I1 / (I2 eps): the first-order push-out's turn per unit depth, by quadrature."""
    i1, i2 = moments(L)
    return (RADIUS - E) * i1 / (i2 * eps)


def row_norm(L: float, E: float, eps: float) -> float:
    """|a|_{D^-1} of the tip's constraint row a(s) = (L - s) n_x, n_x = eps / (r - E) (the outer normal
    of the disc at the tip of the straight stem): (I2 / c2)^(1/2) eps / (r - E), c2 = 1."""
    return np.sqrt(moments(L)[1]) * eps / (RADIUS - E)


def near(eps: float, ds: float, height: float = 1.5, T: float = 1.3):
    scene, model, options = hard_case("near_breakdown_1e-2", f"scene.obstacles.0.center=[{eps},{height}]",
                                      f"solver.ds={ds}", f"solver.T={T}")
    run = simulate(scene, model, options)
    check_run(run, scene, options)
    if run.summary.status == "completed":
        assert_first_push_out_ends_on_the_boundary(run, scene, options)
    return run


@pytest.mark.parametrize("ds", [0.01, 0.005])
def test_catalogue_offsets(ds):
    """At 1e-2 the first push-out asks for more than a linearised round may turn (about 0.78 rad):
    the damped round must stop on the boundary, not throw the stem clear of the disc."""
    scene, model, options = hard_case("near_breakdown_1e-2", f"solver.ds={ds}")
    bounded = simulate(scene, model, options)
    assert bounded.summary.status == "completed"
    assert_first_push_out_ends_on_the_boundary(bounded, scene, options)
    assert bounded.records[-1].tip[0] < -0.3, "the stem slid off the disc on the side of the offset's opposite"
    for name in ("near_breakdown_1e-4", "near_breakdown_1e-6"):
        run = simulate(*hard_case(name, f"solver.ds={ds}"))
        assert run.summary.status == "breakdown" and run.summary.t_end == pytest.approx(1 + ds)
        assert all(np.all(rec.omega == 0) for rec in run.records)


@pytest.mark.parametrize("height", [1.5, 1.5037], ids=["contact-at-a-node", "contact-between-nodes"])
@pytest.mark.parametrize("ds", [0.02, 0.01, 0.005, 0.0025])
def test_threshold_is_the_same_at_every_ds(ds, height):
    """Just below eps* = 7.8e-4: breakdown at the contact; just above: a bounded push-out."""
    below, above = near(7.0e-4, ds, height), near(8.5e-4, ds, height)
    assert below.summary.status == "breakdown" and below.summary.t_end < height - 0.5 + 2 * ds
    assert above.summary.status == "completed"  # and its first push-out ends on the boundary (near)


@pytest.mark.parametrize("height", [1.5, 1.5037])
@pytest.mark.parametrize("ds", [0.01, 0.0025])
def test_rotation_per_depth_is_the_first_order_push_out(ds, height):
    """The ratio and the row norm in the diagnosis are the closed forms above, at the contact's own L and E
    (the row norm by the midpoint rule: 8e-6 off at ds = 0.01)."""
    eps = 1e-4
    run = near(eps, ds, height)
    where = run.summary.breakdown
    measured = float(re.search(r"([0-9.e+-]+) rad per unit depth", where["diagnostic"]).group(1))
    expected = rotation_per_depth(where["s"], where["depth"], eps)
    assert measured == pytest.approx(expected, rel=5e-3)
    assert where["depth"] <= ds
    assert where["row_norm"] == pytest.approx(row_norm(where["s"], where["depth"], eps), rel=1e-4)
