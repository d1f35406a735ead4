"""The estimates of the proof of Theorem 1 on the discrete solution, at ds = 0.02, 0.01, 0.005.

With the time step eps = dt = ds of Section 5:

- (ol4): the penetration a step creates, E before the push-out, is O(eps);
- (ol3), (52): the push-out leaves E = O(E_before^2), below pushout_tol * ds^2, in a
  number of rounds that does not grow with the resolution;
- (59), (mubo): ||omega_k||_Linf and the mass of mu_k are O(eps).  Lemma 3 and
  (ol2) bound both by the penetration they remove, so the constants tested are
  max_k ||omega_k||_Linf / E_k and max_k ||mu_k|| / E_k (E_k = E before the
  push-out of step k), with E_k / ds bounded by (ol4).  The plain ratios
  max_k ||omega_k||_Linf / ds depend also on how deep the grid happens to step
  into the obstacle at first contact (Simulation 2: E_before / ds = 0.49 at
  ds = 0.02 and 0.97 at ds = 0.01 on the same impact), which the quotient by E_k
  removes.

Bounded means: no ratio at a finer resolution exceeds FACTOR times its value at
the coarsest; an O(1) quantity (a constant of the estimate that blows up) would
grow 4x from ds = 0.02 to ds = 0.005.
"""
from __future__ import annotations

import numpy as np
import pytest

from stemsolver import SolverOptions

from tests.stemsolver.paper_scenes import SIM2_T, run_simulation1, run_simulation2

RESOLUTIONS = (0.02, 0.01, 0.005)
FACTOR = 2.0


def estimate_ratios(run, ds: float) -> dict[str, float]:
    records = [rec for rec in run.records[1:] if rec.E_before > SolverOptions().pushout_tol * ds ** 2]
    E = np.array([rec.E_before for rec in records])
    return {
        "E_before/ds (ol4)": E.max() / ds,
        "E_after/ds^2 (ol3)": max(rec.E_after for rec in run.records) / ds ** 2,
        "push-out rounds": max(rec.pushout_iterations for rec in run.records),
        "omega_Linf/E (59)": max(rec.omega_Linf / e for rec, e in zip(records, E)),
        "mu_mass/E (mubo)": max(rec.mu_mass / e for rec, e in zip(records, E)),
    }


def check_bounded(runs) -> None:
    ratios = [estimate_ratios(run, ds) for run, ds in zip(runs, RESOLUTIONS)]
    for run in runs:
        assert run.summary.status == "completed"
    for ratio in ratios:
        assert ratio["E_after/ds^2 (ol3)"] <= SolverOptions().pushout_tol
        assert ratio["push-out rounds"] <= ratios[0]["push-out rounds"] + 1
    for key in ("E_before/ds (ol4)", "omega_Linf/E (59)", "mu_mass/E (mubo)"):
        values = np.array([ratio[key] for ratio in ratios])
        assert values.min() > 0, key
        assert np.all(values[1:] <= FACTOR * values[0]), (key, values)


def test_estimates_simulation1():
    check_bounded([run_simulation1(1.2, ds) for ds in RESOLUTIONS])


def test_estimates_simulation2_first_contacts():
    """Simulation 2 (gamma = 7) up to t = 3: the impact on the small disc and the first turn around it."""
    check_bounded([run_simulation2(7.0, ds, T=3.0) for ds in RESOLUTIONS])


@pytest.mark.slow
@pytest.mark.parametrize("gamma", [7.0, 4.0])
def test_estimates_simulation2_to_the_final_time(gamma):
    check_bounded([run_simulation2(gamma, ds, T=SIM2_T) for ds in RESOLUTIONS])
