"""Helpers of the hard-case tests: compose ``conf/experiment/hard/*`` and check a run step by step."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hydra import compose, initialize_config_dir

from pipeline.build import build
from pipeline.config import register
from stemsolver import simulate
from stemsolver.contact import DistanceField
from stemsolver.records import STATUSES

CONF = Path(__file__).resolve().parents[2] / "conf"


def hard_config(name: str, *overrides: str):
    """The composed config of ``+experiment=hard/NAME OVERRIDES``."""
    register()
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3", job_name="pipeline"):
        return compose("config", overrides=[f"+experiment=hard/{name}", *overrides])


def hard_case(name: str, *overrides: str):
    """Scene, model and solver options of a hard case, built and validated as the app does."""
    return build(hard_config(name, *overrides))


def run_hard(name: str, *overrides: str):
    return simulate(*hard_case(name, *overrides))


def turns(record) -> np.ndarray:
    """|int_0^s omega_k| at the segment ends: the rotation the push-out gave each tangent."""
    lengths = np.linalg.norm(np.diff(record.P, axis=0), axis=1)
    return np.abs(np.cumsum(record.omega * lengths)) if record.omega.ndim == 1 else \
        np.linalg.norm(np.cumsum(record.omega * lengths[:, None], axis=0), axis=1)


def check_run(run, scene, options) -> None:
    """The invariants every step of every run must hold (issue 5), checked independently of the solver.

    Finite state; |k| = 1 (segment lengths equal their parameter lengths, alpha = inf)
    and the total length exact; the grown part outside every obstacle up to the
    push-out tolerance (Ego), (ol3), except at a breakdown step; mu >= 0.  Where mu
    lives (complementary slackness) is checked on each dual by :class:`DualSpy`.
    """
    assert run.summary.status in STATUSES[:3]
    field = DistanceField(scene.obstacles)
    tol = options.pushout_tol * options.ds ** 2
    last = len(run.records) - 1
    for i, rec in enumerate(run.records):
        for value in (rec.P, rec.omega, rec.mu, *rec.scalars().values()):
            assert np.all(np.isfinite(value)), f"step {rec.step}: non-finite value"
        ell = np.linalg.norm(np.diff(rec.P, axis=0), axis=1)
        h = np.minimum(options.ds, rec.t - options.ds * np.arange(len(ell)))
        assert np.abs(ell - h).max() < 1e-12, f"step {rec.step}: |k| drifted"
        assert abs(rec.length - rec.t) < 1e-10
        if not scene.obstacles:
            continue
        phi = field.sdist(rec.P[1:])[0]
        if not (i == last and run.summary.status == "breakdown"):
            assert phi.min() >= -tol, f"step {rec.step}: a node {-phi.min():.3g} deep inside"
        assert np.all(rec.mu >= 0)


class DualSpy:
    """Records every least-distance dual the push-out solves and checks its KKT conditions.

    For  min |u|^2 / 2  s.t.  B u >= h  with G = B B^T and u = B^T mu (410), the
    multipliers must satisfy mu >= 0, G mu >= h (primal feasibility) and
    mu_j (G mu - h)_j = 0 (complementary slackness: mu lives on the linearised
    contact set (chik)), relative to the depth and to the largest mu.  Duals at the
    edge of infeasibility, |u| / |h| > 1e6 (where ``least_distance`` gives up, its
    1 - h.w <= 1e-12), are near (B): their residual grows with cond(G) and the
    push-out rejects them as a breakdown; they are counted, not checked.
    """

    def __init__(self, monkeypatch):
        from stemsolver import dual

        self.solve = dual.least_distance
        self.residuals: list[float] = []
        self.infeasible = self.near_breakdown = 0
        monkeypatch.setattr(dual, "least_distance", self)

    def __call__(self, gram, h):
        mu = self.solve(gram, h)
        if mu is None:
            self.infeasible += 1
            return mu
        assert np.all(mu >= 0)
        depth = np.abs(h).max()
        if depth > 0 and np.sqrt(mu @ gram @ mu) > 1e6 * depth:
            self.near_breakdown += 1
        elif depth > 0 and mu.max() > 0:
            slack = gram @ mu - h
            infeasibility = max(-slack.min(), 0.0) / depth
            complementarity = np.abs(mu * slack).max() / (mu.max() * depth)
            self.residuals.append(float(max(infeasibility, complementarity)))
        return mu

    def worst(self) -> float:
        return max(self.residuals, default=0.0)


@pytest.fixture
def dual_spy(monkeypatch):
    return DualSpy(monkeypatch)
