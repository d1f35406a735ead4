"""Helpers of the hard-case tests: compose ``conf/experiment/hard/*`` and check a run step by step."""
from __future__ import annotations

import copy
from types import SimpleNamespace

import numpy as np
import pytest

from pipeline.config.build import build
from pipeline.config.compose import compose
from stemsolver import simulate
from stemsolver.shapes.field import DistanceField
from stemsolver.run.records import SOLVER_STATUSES

from tests.stemsolver.pushout.linearised import cancelling_rows, dense_rows, kkt_residual, least_turn




def hard_config(name: str, *overrides: str):
    """The composed config of ``+experiment=hard/NAME OVERRIDES``."""
    return compose([f"+experiment=hard/{name}", *overrides])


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


def assert_first_push_out_ends_on_the_boundary(run, scene, options) -> None:
    """At the first step whose push-out had work to do (E before > tol), the stem ends on the
    boundary: -tol <= min Phi <= 1e-3 ds over the grown part, Phi from each obstacle's own sdist.

    Any correct push-out stops there: inside is infeasible, and a stem thrown clear of the
    obstacle rotated by more than it had to (a damped round applied in full).
    """
    tol = options.pushout_tol * options.ds ** 2
    first = next(rec for rec in run.records if rec.E_before > tol)
    gap = min(float(o.sdist(first.P[1:])[0].min()) for o in scene.obstacles)
    assert -tol <= gap <= 1e-3 * options.ds, f"step {first.step}: min Phi = {gap:.3g} after the push-out"


def check_run(run, scene, options) -> None:
    """The invariants every step of every run must hold (issue 5), checked independently of the solver.

    Finite state; |k| = 1 (segment lengths equal their parameter lengths, alpha = inf)
    and the total length exact; the grown part outside every obstacle up to the
    push-out tolerance (Ego), (ol3), except at a breakdown step; mu >= 0.  Where mu
    lives (complementary slackness) is checked on each dual by :class:`DualSpy`.
    """
    assert run.summary.status in SOLVER_STATUSES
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
    """Records the last linearised program of every push-out and checks its KKT conditions
    against the dense constraint rows of :mod:`linearised`, built from (disp)/(gomdef), not
    against the solver's own Gram matrix.

    The multipliers mu of each solved program must satisfy mu >= 0, feasibility of the
    linearised constraint Phi_j + A_j omega >= 0 on every candidate, and mu_j (Phi_j +
    A_j omega) = 0 (complementary slackness: mu lives on the linearised contact set (chik)),
    with omega = D^{-1} A^T mu (410), relative to the depth and to the largest mu.  Programs
    at the edge of infeasibility, |u| / depth > 1e6 (|u|^2 twice the energy), are near (B):
    their residual grows with the conditioning and the push-out rejects them as a breakdown;
    they are counted, not checked.

    In the SQP the program is min (E33) s.t. A omega >= b with the rows A at the iterate
    (exact derivatives of (pig) in the plane, where rotations commute): the check is that of
    Phi_j + A_j omega >= 0 with -b in place of Phi.

    This is the one place that knows how the push-out hands its program out
    (``PushOut.keep``, which the last push-out of each compiled call of a simulation passes through with
    its arguments, the first two the tangents of P(t_k-) the push-out starts from, and ``PushOut.program``;
    with one step a call, every push-out): adapt it here when the push-out changes.
    """

    def __init__(self, monkeypatch):
        from stemsolver.pushout import sqp as pushout
        from stemsolver.run import solver

        self.residuals: list[float] = []
        self.infeasible = self.near_breakdown = self.certified = 0
        keep = pushout.PushOut.keep

        def checked(push_out, stem, call, done):
            breakdown = keep(push_out, stem, call, done)
            start, self.rate = copy.copy(stem), push_out.breakdown_rate
            start.k, start.k_ext = call[0], call[1]  # P(t_k-), on the grid of t_k
            self.check(start, push_out.model, push_out.program, SimpleNamespace(breakdown=breakdown,
                                                                                E_before=done.E_before))
            return breakdown

        monkeypatch.setattr(pushout.PushOut, "keep", checked)
        monkeypatch.setattr(solver, "STEPS_PER_CALL", 1)  # a compiled call a step: every push-out is kept

    def check(self, start, model, program, out) -> None:
        if out.breakdown is not None:
            self.infeasible += "vanish" in out.breakdown.message
            self.certified += start.dim == 2 and self.certify(start, model, program, out)
            return
        if program.work.size == 0:  # nothing violated at omega = 0 and no warm start: omega = 0, no program
            return
        assert start.dim == 2, "the dense rows of linearised are those of the plane"
        iterate = start.with_tangents(program.k)  # W = c2 in the plane: the weights need no start tangents
        nodes = iterate.nodes()
        residual, size = kkt_residual(iterate, model, nodes, program.node, program.normal, -program.b,
                                      program.work, program.mu[program.work])
        if size > 1e6:
            self.near_breakdown += 1
        elif program.mu.max() > 0:
            self.residuals.append(residual)

    def certify(self, start, model, program, out) -> bool:
        """An independent certificate of a breakdown (B) from the dense rows of its working set at
        the iterate.  A rotation out of proportion needs the least-energy omega of the dense program
        to turn by more than breakdown_rate * E (99% of it: the solver sums at the segment middles).
        "Rows vanish or cancel" needs y >= 0 with A^T y = 0 and b . y > 0 (Farkas), or rows that
        cancel only up to rounding, so that the least push-out they allow is out of proportion as
        above or none exists (a tip heading into the corner point of two discs: rows of rank 2 of
        4, no omega of the exact least-distance program meets them)."""
        iterate = start.with_tangents(program.k)
        work = program.work
        rows = dense_rows(iterate, iterate.nodes(), program.node[work], program.normal[work])
        out_of_proportion = (lambda: least_turn(iterate, model, rows, program.b[work])
                             > 0.99 * self.rate * out.E_before)
        if "vanish" in out.breakdown.message:
            return cancelling_rows(rows, program.b[work]) or out_of_proportion()
        if "per unit depth" in out.breakdown.message:
            return out_of_proportion()
        return False

    def worst(self) -> float:
        return max(self.residuals, default=0.0)


@pytest.fixture
def dual_spy(monkeypatch):
    return DualSpy(monkeypatch)
