"""The operator-splitting scheme of Section 5 (step 2 of the proof of Theorem 1).

One step from t_{k-1} to t_k = t_{k-1} + dt:

1. regular operator (41): k(s) <- R[dt int_0^{s ^ t_{k-1}} Psi d sigma] k(s), with
   Psi of (PSD)/(PSD2) (module :mod:`stemsolver.regular.forces`), by the scheme's step
   (module :mod:`stemsolver.regular.schemes`: Lie, forward Euler, exponential midpoint
   or Strang half steps), which also
2. grows the tip to t_k, new cells continuing the tip direction (Pex);
3. push-out operator (pig), (pig2): module :mod:`stemsolver.pushout.sqp`.

``Simulation.step()`` makes one step, the three operators and the figures of its record, in
one compiled call (:func:`step`: a call from Python unboxes each argument and boxes each result,
so the operators composed in Python cost a few microseconds each at every step; the grid of t_k,
which depends on the time only, and its weights e^{-beta age} by numpy's exp are made beforehand;
the operator objects step one operator alone: ``scheme.advance``, ``push_out(stem)``), and returns its
:class:`~stemsolver.run.records.StepRecord` (``Simulation.prepare()`` first loads the kernels the
steps call, so that the phase clocks of the first step time the step and not the loading);
``Simulation.steps()`` loops over it and yields the records (step 0 is the initial stem), so a
caller can stream them;
``summary`` is set when the generator ends.  ``simulate`` runs to the end and
returns a :class:`Run`: the metrics of every step (``Run.frame()``) and the
records of every ``SolverOptions.keep_every``-th step (``Run.curves()``).  A stop
condition ``until`` (a callable on the record, e.g. "the tip reached height h")
ends a run early with status ``stopped``.
"""
from __future__ import annotations

import copy
import time
from collections import namedtuple
from dataclasses import dataclass
from typing import Callable, Iterator

import numpy as np

from ..shapes.field import DistanceField
from ..errors import ConfigError
from ..regular.forces import GrowthField
from ..compiled.clock import KERNEL_CLOCK, monotonic
from ..compiled.jit import kernel
from ..problem.model import EFFECTS, Model, Scene, SolverOptions, active_effects
from ..pushout import sqp
from ..pushout.sqp import PushOut
from .records import RunSummary, Status, StepRecord
from ..regular.schemes import make_scheme, regular_advance
from ..problem.stem import Stem, decay_of, grid_at
from ..work import Work


@kernel
def figures(k, lengths, omega, phi, mass, tol):
    """The numbers of a step's record from the tangents k, omega_k (n, r), Phi at the nodes 1..n
    and the masses of mu_k at the nodes 0..n (both empty when no push-out ran), in one pass:
    the nodes P, the contact set chi (the nodes with Phi <= tol or a mass) and mu on it,
    ||omega|| in L2 (with the lengths ell) and in Linf, sum mu, max | |k| - 1 |, the length
    of the polygon P, and whether every entry of k is finite."""
    n, d = k.shape
    P = np.empty((n + 1, d))
    p0 = p1 = p2 = 0.0  # the running sums of the nodes in numbers (registers), not read back from P
    P[0, 0], P[0, 1] = p0, p1
    if d == 3:
        P[0, 2] = p2
    in_chi = np.zeros(n + 1, dtype=np.bool_)
    square = most = length = 0.0
    least_norm, largest_norm = 1.0, 1.0  # the extremes of |k_l|^2: | |k| - 1 | is largest at one of them
    finite = True
    for l in range(n):
        x0, x1 = p0 + lengths[l] * k[l, 0], p1 + lengths[l] * k[l, 1]
        norm, step = k[l, 0] ** 2 + k[l, 1] ** 2, (x0 - p0) ** 2 + (x1 - p1) ** 2
        finite = finite and np.isfinite(k[l, 0]) and np.isfinite(k[l, 1])
        p0, p1 = x0, x1
        P[l + 1, 0], P[l + 1, 1] = p0, p1
        if d == 3:
            x2 = p2 + lengths[l] * k[l, 2]
            norm, step = norm + k[l, 2] ** 2, step + (x2 - p2) ** 2
            finite = finite and np.isfinite(k[l, 2])
            p2 = x2
            P[l + 1, 2] = p2
        least_norm, largest_norm = min(least_norm, norm), max(largest_norm, norm)
        length += np.sqrt(step)
        size = 0.0
        for q in range(omega.shape[1]):
            size += omega[l, q] ** 2
        square += size * lengths[l]
        most = max(most, size)  # the largest |omega_l|^2: sqrt is monotone, so its root is the largest |omega_l|
        in_chi[l + 1] = len(phi) > 0 and phi[l] <= tol
    drift = max(abs(np.sqrt(largest_norm) - 1), abs(np.sqrt(least_norm) - 1))
    for j in range(len(mass)):
        in_chi[j] = in_chi[j] or mass[j] > 0
    chi = np.flatnonzero(in_chi)
    mu = mass[chi] if len(mass) else np.zeros(len(chi))
    return P, chi, mu, np.sqrt(square), np.sqrt(most), mu.sum(), drift, length, finite


#: What :func:`step` returns: the tangents k0 and extension k_ext0 of P(t_k-) (the stem after the regular
#: step), clinging's query bounds, the counts of the regular step (the points where grad psi was evaluated,
#: the seconds of the clinging queries and of the Psi steps), the seconds of the regular step and of the
#: push-out; the fields of the push-out's :data:`~stemsolver.pushout.sqp.Outcome` that the simulation keeps
#: (its k and k_ext the state at t_k) and its :data:`~stemsolver.pushout.sqp.Diagnosis`; the figures of the
#: record.  (A call from Python boxes every array it returns, about 0.3 us each: Phi and the masses stay
#: inside, read by the figures.)
Stepped = namedtuple("Stepped", ("k0", "k_ext0", "query", "counts", "seconds_regular", "seconds_pushout", "status",
                                 "rounds", "E_before", "E_after", "energy", "omega", "k", "k_ext", "active",
                                 "diagnosis", "P", "chi", "mu", "omega_L2", "omega_Linf", "mu_mass", "k_drift",
                                 "length", "finite"))


@kernel
def step(regular, push, contact, tol):
    """A whole step in one compiled call: the regular step with growth (``regular_advance(*regular)``),
    the push-out (:func:`~stemsolver.pushout.sqp.rounds` of k0, k_ext0 and ``push``) if ``contact``, and
    the figures of the record (:func:`figures`, ``tol`` the push-out's), each part timed by the kernel's
    clock.  Without contact omega_k is 0 and Phi and mu are empty, as for a record without a push-out.
    Returns :data:`Stepped`."""
    start = monotonic()
    k, k_ext, h, t0, t, ds, kind, grids, psi, query, shapes = regular
    k0, k_ext0, query, counts = regular_advance(k, k_ext, h, t0, t, ds, kind, grids, psi, query, shapes)
    advanced = monotonic()
    n, r = len(k0), 1 if k0.shape[1] == 2 else 3
    if contact:
        ell, decay, age, weights, shapes, controls, warm, last, factor = push
        done = sqp.rounds(k0, k_ext0, ell, decay, age, weights, shapes, controls, warm, last, factor)
        status, count, E_before, E_after, J = done.status, done.rounds, done.E_before, done.E_after, done.energy
        omega, k, k_ext, phi, mass, active = done.omega, done.k, done.k_ext, done.phi, done.mass, done.active
        diagnosis = done.diagnosis
    else:
        status, count, E_before, E_after, J = sqp.SOLVED, 0, 0.0, 0.0, 0.0
        omega, k, k_ext = np.zeros((n, r)), k0, k_ext0
        phi, mass, active = np.zeros(0), np.zeros(0), np.zeros(0, dtype=np.int64)
        diagnosis = sqp.Diagnosis(0.0, 0.0, 0, 0.0, 0.0, 0.0, 0.0)
    pushed = monotonic()
    P, chi, mu, omega_L2, omega_Linf, mu_mass, k_drift, length, finite = figures(k, push[0], omega, phi, mass, tol)
    return Stepped(k0, k_ext0, query, counts, advanced - start, pushed - advanced,
                   status, count, E_before, E_after, J, omega, k, k_ext, active, diagnosis, P, chi, mu,
                   omega_L2, omega_Linf, mu_mass, k_drift, length, finite)


class Simulation:
    """A validated run of the model: ``step()`` makes one step, ``steps()`` all of them to T.

    Its parts are operator objects on the stem: the scheme (regular step (41) and
    growth (Pex)), the growth field Psi (``growth``), the distance field
    (``field``) and the push-out (pig) (``push_out``); they all count their work
    into ``work``.  ``effects``: the effects evaluated, by default those the
    scene and model call for (:func:`~stemsolver.problem.model.active_effects`); a test
    adds one that the scene or model makes vanish to compare it with the skipped
    computation.  ``start``: the state at the first time, by default the scene's
    initial stem on the grid of ``options`` (checked to be outside the obstacles).
    """

    def __init__(self, scene: Scene, model: Model, options: SolverOptions,
                 effects: frozenset[str] | None = None, start: Stem | None = None):
        scene.validate()
        model.validate()
        self.t0 = scene.stem.birth_time(model.alpha) if start is None else start.t
        options.validate(self.t0)
        if options.tolerance is not None:
            raise ConfigError("solver.tolerance", "a Simulation runs one resolution",
                              "run the ladder of resolutions: stemsolver.run_ladder")
        self.effects = active_effects(scene, model) if effects is None else frozenset(effects)
        if not self.effects <= set(EFFECTS):
            raise ConfigError("effects", f"unknown effects {sorted(self.effects - set(EFFECTS))}",
                              f"choose from {EFFECTS}")
        if "clinging" in self.effects and model.clinging is None:
            raise ConfigError("effects", "asks for clinging but the model has none",
                              "give model.clinging (gamma = 0 for zero strength)")
        self.scene, self.model, self.options = scene, model, options
        self.scheme = make_scheme(options.scheme)
        self.dt = options.step
        self.work = Work(self.effects, len(scene.obstacles))
        self.field = DistanceField(scene.obstacles, evaluations=self.work.distance_evaluations)
        self.growth = GrowthField(model, self.effects, self.field, scene.dim, self.work)
        self.push_out = PushOut(self.field, model, options)
        if start is None:
            k, h = scene.stem.discretize(options.ds, model.alpha)
            start = Stem(k, h, options.ds, model.alpha, scene.stem.tip_tangent())
            scene.check_outside(start.nodes())
        self.stem = start
        self.n_steps = int(np.ceil((options.T - self.t0) / self.dt - 1e-9))
        self.steps_made = 0  # k of the last state: step k reaches t_k
        self.ending: tuple[Status, str, dict | None] | None = None  # set by the step that ends the run early
        self.summary: RunSummary | None = None

    def prepare(self) -> None:
        """Load the compiled kernels this run's steps call (from the numba cache, or compile them) before
        the next step, so that its phase clocks (``seconds``, the work's ``seconds``) time the step alone:
        the first step of a process would otherwise count the loads, tens of milliseconds, more than
        many a run's steps.  It makes the record and one step of a copy of the simulation, whose arguments
        have the types of the run's; the simulation itself, its state and its counters are left as they are."""
        if self.ending is None and self.steps_made < self.n_steps:
            trial = copy.deepcopy(self)
            trial.record()
            trial.step()

    def record(self) -> StepRecord:
        """The record of the current state with no push-out (step 0, the initial stem): omega 0, Phi and
        mu empty, through the step's own pass (:func:`figures`)."""
        stem = self.stem
        omega = np.zeros((stem.n, 1 if stem.dim == 2 else 3))
        nodes, chi, mu, omega_L2, omega_Linf, mu_mass, k_drift, length, _ = figures(
            stem.k, stem.lengths, omega, np.zeros(0), np.zeros(0), float(self.push_out.tol))
        return StepRecord(
            step=self.steps_made, t=stem.t, P=nodes, chi=chi, mu=mu, omega=omega.reshape(stem.n) if stem.dim == 2
            else omega, E_before=0.0, E_after=0.0, omega_L2=omega_L2, omega_Linf=omega_Linf, mu_mass=mu_mass,
            energy=0.0, pushout_iterations=0, k_drift=k_drift, length=length, seconds={})

    def step(self) -> StepRecord:
        """Step k from t_{k-1} to t_k: the scheme's regular step (41) with growth (Pex), then the
        push-out (pig) if contact is an effect, in one compiled call (:func:`step`); returns the
        record of the state at t_k.

        A step after which the run cannot go on sets ``ending``: a breakdown (B) of the push-out
        (its record is the state the push-out reached), or a non-finite tangent (``failed``).
        """
        self.steps_made += 1
        t_new = min(self.t0 + self.steps_made * self.dt, self.options.T)
        stem, growth, push_out, beta = self.stem, self.growth, self.push_out, self.growth.beta
        end = grid_at(t_new, stem.ds, stem.alpha)
        decay = decay_of(end.age, beta)
        given = push_out.given(stem.dim, t_new, end.lengths, decay, end.age)
        contact = "contact" in self.effects
        clock = time.perf_counter()
        done = step(self.scheme.arguments(stem, growth, t_new), given, contact, float(push_out.tol))
        seconds = {"regular": done.seconds_regular}
        if not KERNEL_CLOCK:  # no clock inside the kernels: the whole call is the step's regular phase
            seconds["regular"] = time.perf_counter() - clock
        stem.step_to(done.k, done.k_ext, end, (beta, decay))
        growth.middle_bounds.middles, growth.middle_bounds.least = done.query
        growth.count(*done.counts)
        breakdown = None
        if contact:
            seconds["pushout"] = done.seconds_pushout
            self.work.qp_solves += done.rounds
            breakdown = push_out.keep(stem, (done.k0, done.k_ext0) + given, done)
        for phase, sec in seconds.items():
            self.work.seconds[phase] += sec
        record = StepRecord(
            step=self.steps_made, t=stem.t, P=done.P, chi=done.chi, mu=done.mu,
            omega=done.omega.reshape(stem.n) if stem.dim == 2 else done.omega, E_before=done.E_before,
            E_after=done.E_after, omega_L2=done.omega_L2, omega_Linf=done.omega_Linf, mu_mass=done.mu_mass,
            energy=done.energy, pushout_iterations=done.rounds, k_drift=done.k_drift, length=done.length,
            seconds=seconds)
        if not done.finite:
            self.ending = Status.FAILED, f"non-finite tangent at t = {t_new:.6g}", None
        elif breakdown is not None:
            self.ending = Status.BREAKDOWN, f"t = {t_new:.6g}: {breakdown.message}", {
                "t": t_new, "s": breakdown.s, "node": breakdown.node, "point": breakdown.point.tolist(),
                "row_norm": breakdown.row_norm, "depth": breakdown.depth, "diagnostic": breakdown.message}
        return record

    def steps(self, until: Callable[[StepRecord], bool] | None = None) -> Iterator[StepRecord]:
        """Advance to T, yielding one record per step, step 0 (the initial stem) first, and the
        record of a breakdown step (not that of a failed one); sets ``summary`` at the end.

        ``until``: a stop condition; the run ends with status ``stopped`` after the first record
        for which it is true, before the final time."""
        record = self.record()
        yield record
        while self.ending is None and self.steps_made < self.n_steps:
            if until is not None and until(record):
                self.ending = Status.STOPPED, f"the stop condition held at t = {record.t:.6g}", None
                break
            record = self.step()
            if self.ending is None or self.ending[0] is Status.BREAKDOWN:
                yield record
        status, message, breakdown = self.ending or (Status.COMPLETED, "", None)
        self.summary = RunSummary(status, message, self.steps_made, self.stem.t, tuple(sorted(self.effects)),
                                  self.work.phase_seconds(), self.work.counters(), breakdown)

    def run(self, callback: Callable[[StepRecord], None] | None = None,
            until: Callable[[StepRecord], bool] | None = None) -> Run:
        """All the steps: the metrics of each, the record of every ``keep_every``-th and of the
        last; ``callback`` sees each record as it is made, ``until`` is a stop condition (:meth:`steps`)."""
        rows, records, every = [], [], self.options.keep_every
        for record in self.steps(until):
            rows.append(record.scalars())
            if record.step % every == 0:
                records.append(record)
            if callback is not None:
                callback(record)
        if record.step % every:
            records.append(record)
        return Run(self.summary, records, rows)


@dataclass
class Run:
    """A finished run: its summary, the records kept (every ``keep_every``-th step and the last,
    :class:`~stemsolver.run.records.StepRecord`) and the metrics row of every step."""

    summary: RunSummary
    records: list[StepRecord]
    rows: list[dict[str, float]]

    def frame(self):
        """The metrics of every step as a pandas DataFrame indexed by ``step`` (columns ``t`` and
        :data:`stemsolver.run.metrics.METRICS`); pandas is imported here only, for a notebook."""
        import pandas as pd

        return pd.DataFrame(self.rows).set_index("step")

    def curves(self) -> list[tuple[float, np.ndarray]]:
        """(t, P) of the records kept: the time and the nodes of the grown part, (n + 1, d)."""
        return [(record.t, record.P) for record in self.records]


def simulate(scene: Scene, model: Model, options: SolverOptions,
             callback: Callable[[StepRecord], None] | None = None,
             until: Callable[[StepRecord], bool] | None = None) -> Run:
    """Run the model to the final time, or until ``until(record)`` holds (status ``stopped``);
    ``callback`` sees each record as it is made."""
    return Simulation(scene, model, options).run(callback, until)
