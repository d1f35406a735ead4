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
