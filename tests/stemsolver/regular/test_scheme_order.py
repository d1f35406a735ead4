"""Design orders of the schemes on free growth, dt < ds, and |k| = 1 under exact rotations."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pipeline.studies.accuracy import load_scene, run
from stemsolver import simulate
from stemsolver.geometry.curves import curve_distance
from stemsolver.regular.schemes import SCHEME_CLASSES

COARSE = (0.02, 0.01, 0.005)


@pytest.fixture(scope="module")
def free():
    return load_scene("free")


def self_convergence_order(curves) -> float:
    """Order from three resolutions h, h/2, h/4 without a reference (Richardson):
    log2(|P_h - P_{h/2}| / |P_{h/2} - P_{h/4}|), curves compared at equal arc length."""
    coarse, mid, fine = curves
    return float(np.log2(curve_distance(coarse, mid) / curve_distance(mid, fine)))


@pytest.mark.parametrize("name", sorted(SCHEME_CLASSES))
def test_order_on_free_growth_matches_design(free, name):
    scene, model, base = free
    curves = [run(scene, model, dataclasses.replace(base, scheme=name, ds=ds, dt=ds)).last.P for ds in COARSE]
    assert abs(self_convergence_order(curves) - SCHEME_CLASSES[name].order) <= 0.3


def test_rotation_is_first_order_in_dt_at_fixed_ds(free):
    """dt = ds/m, m = 1, 2, 4: the partial tip segment keeps the O(dt) error of Lie splitting."""
    scene, model, base = free
    ds = 0.01
    curves = [run(scene, model, dataclasses.replace(base, scheme="rotation", ds=ds, dt=ds / m)).last.P
              for m in (1, 2, 4)]
    assert abs(self_convergence_order(curves) - 1) <= 0.3


@pytest.mark.parametrize("name", [n for n in sorted(SCHEME_CLASSES) if n != "euler"])
def test_exact_rotations_keep_unit_tangents_through_contact(name):
    scene, model, base = load_scene("simulation1")
    records = simulate(scene, model, dataclasses.replace(base, scheme=name, ds=0.02, dt=0.01)).records
    assert max(r.pushout_iterations for r in records) > 0
    assert max(r.k_drift for r in records) < 1e-12


def test_forward_euler_drifts_off_the_unit_sphere():
    """The check above can fail: the paper's update k + dt I x k does not keep |k| = 1."""
    scene, model, base = load_scene("simulation1")
    records = simulate(scene, model, dataclasses.replace(base, scheme="euler", ds=0.02)).records
    assert records[-1].k_drift > 1e-6
