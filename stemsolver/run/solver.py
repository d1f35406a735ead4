"""The operator-splitting scheme of Section 5 (step 2 of the proof of Theorem 1).

One step from t_{k-1} to t_k = t_{k-1} + dt:

1. regular operator (41): k(s) <- R[dt int_0^{s ^ t_{k-1}} Psi d sigma] k(s), with
   Psi of (PSD)/(PSD2) (module :mod:`stemsolver.regular.forces`), by the scheme's step
   (module :mod:`stemsolver.regular.schemes`: Lie, forward Euler, exponential midpoint
   or Strang half steps), which also
2. grows the tip to t_k, new cells continuing the tip direction (Pex);
3. push-out operator (pig), (pig2): module :mod:`stemsolver.pushout.sqp`.

Steps are made in blocks, each one compiled call (:func:`block`: a loop of steps, each the three
operators and the figures of its record, that carries the state, the push-out's warm start and its last
omega_k from each step to the next; a call from Python unboxes each argument and boxes each result, and
the Python between calls costs microseconds, so operators composed in Python cost that at every step).
The grids of the steps' times, which depend on the time only, and their weights e^{-beta age} by numpy's
exp are made beforehand for the whole block (``Simulation.schedule``); the operator objects step one
operator alone (``scheme.advance``, ``push_out(stem)``).  ``Simulation.block(size)`` makes up to ``size``
steps and returns their records (:class:`~stemsolver.run.records.StepRecord`); ``Simulation.step()`` is a block of
one (``Simulation.prepare()`` first loads the kernels the steps call, so that the phase clocks of the
first step time the step and not the loading); ``Simulation.steps()`` makes blocks of ``steps_per_call``
steps (:data:`STEPS_PER_CALL`; one at a time with a stop condition) and yields the records one by one
(step 0 is the initial stem), so a caller can stream them; a block ends early at a step that ends the run.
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
from ..geometry.vectors import nodes_and_middles
from ..problem.model import EFFECTS, Model, Scene, SolverOptions, active_effects
from ..pushout import sqp
from ..pushout.sqp import PushOut
from .records import RunSummary, Status, StepBlock, StepRecord, joined
from ..regular.schemes import make_scheme, regular_advance
from ..problem.stem import Grid, Stem, decay_of, grids_at
from ..work import Work


@kernel
def figures(k, lengths, omega, phi, mass, tol, middles, P, M):
    """The numbers of a step's record from the tangents k, omega_k (n, r), Phi at the nodes 1..n
    and the masses of mu_k at the nodes 0..n (both empty when no push-out ran): the nodes P, with
    ``middles`` the segment middles M too (where the next step's clinging query starts; else empty),
    the contact set chi (the nodes with Phi <= tol or a mass) and mu on it, ||omega|| in L2 (with the
    lengths ell) and in Linf, sum mu, max | |k| - 1 |, the length of the polygon P, and whether every
    entry of k is finite: whether that length is (a NaN or an infinite entry of k makes its node's
    step, and so the sum, NaN or infinite; finite unit tangents on lengths of a grid give a finite sum).

    ``P`` and ``M``: the nodes and middles of k where the push-out's last iterate made them (the same
    numbers as :func:`~stemsolver.geometry.vectors.nodes_and_middles`), else empty, (0, d): then they are
    made here (M only when asked for).  One pass over the segments reads the nodes for the rest."""
    n, d = k.shape
    if len(P) == 0 or (middles and len(M) == 0):
        P, M = nodes_and_middles(k, lengths, middles)
    r = omega.shape[1]
    square = most = length = 0.0
    least_norm, largest_norm = 1.0, 1.0  # the extremes of |k_l|^2: | |k| - 1 | is largest at one of them
    for l in range(n):
        norm = k[l, 0] ** 2 + k[l, 1] ** 2
        step = (P[l + 1, 0] - P[l, 0]) ** 2 + (P[l + 1, 1] - P[l, 1]) ** 2
        if d == 3:
            norm, step = norm + k[l, 2] ** 2, step + (P[l + 1, 2] - P[l, 2]) ** 2
        least_norm, largest_norm = min(least_norm, norm), max(largest_norm, norm)
        length += np.sqrt(step)
        size = omega[l, 0] ** 2
        if r == 3:
            size = size + omega[l, 1] ** 2 + omega[l, 2] ** 2
        square += size * lengths[l]
        most = max(most, size)  # the largest |omega_l|^2: sqrt is monotone, so its root is the largest |omega_l|
    drift = max(abs(np.sqrt(largest_norm) - 1), abs(np.sqrt(least_norm) - 1))
    in_chi = np.zeros(n + 1, dtype=np.bool_)
    if len(phi):
        for l in range(n):
            in_chi[l + 1] = phi[l] <= tol
    for j in range(len(mass)):
        in_chi[j] = in_chi[j] or mass[j] > 0
    chi = np.flatnonzero(in_chi)
    mu = mass[chi] if len(mass) else np.zeros(len(chi))
    return P, chi, mu, np.sqrt(square), np.sqrt(most), mu.sum(), drift, length, np.isfinite(length), \
        M if middles else np.empty((0, d))


#: The last push-out of a :meth:`Simulation.block`, what :meth:`~stemsolver.pushout.sqp.PushOut.keep` reads of
#: it: how its rounds ended, their number, E before it, its omega_k (n, r), the keys of its active pairs and
#: its diagnosis.
Kept = namedtuple("Kept", ("status", "rounds", "E_before", "omega", "active", "diagnosis"))


STEPS_PER_CALL = 16  # steps a compiled call in steps(): 16 steps of grids stay in the cache

#: The scalars of a step's record, in the columns of :data:`Block`'s ``scalars`` (then the d coordinates of its tip).
SCALARS = ("E_before", "E_after", "omega_L2", "omega_Linf", "mu_mass", "energy", "pushout_iterations", "k_drift",
           "length", "seconds_regular", "seconds_pushout", "nodes", "contacts")

#: What :func:`block` returns: the steps made; the state after the last (tangents k, extension k_ext, clinging's
#: query bounds, the warm start of the next push-out); the
#: figures of each step's record (lists of P, chi, mu and omega_k (n, r), and :data:`SCALARS` and the tip a row a
#: step);
#: the work (the regular steps' counts summed, the push-out rounds summed); and the last step's push-out: the
#: tangents k0 and extension k_ext0 it started from, the warm start, last omega_k and factor e^{-beta dt} it
#: was given, its status, E before it and diagnosis, whether its tangents are finite.
Block = namedtuple("Block", ("made", "k", "k_ext", "query", "warm", "P", "chi", "mu", "omega",
                             "scalars", "counts", "rounds", "k0", "k_ext0", "warm_in", "last_in", "factor_in",
                             "status", "E_before", "diagnosis", "finite"))


@kernel
def scheduled(schedule, g):
    """Grid g of a block's ``schedule`` (:func:`block`): its parameter lengths h, ages, lengths ell and
    weights e^{-beta age}, views of the schedule's arrays."""
    h, age, lengths, decay, offsets = schedule[2:]
    a, b = offsets[g], offsets[g + 1]
    return h[a:b], age[a:b], lengths[a:b], decay[a:b]


@kernel(inline=True)
def frozen_grid(schedule, g, j, first):
    """Slot j (from 1) of the grids of a step whose frozen grids start at g: (ell, e^{-beta age}) of frozen
    grid j, ``first`` (the grid at the step's start) past the step's frozen grids (``schedule[1]`` of them)."""
    if j > schedule[1]:
        return first
    return scheduled(schedule, g + j - 1)[2:]


@kernel
def block(start, schedule, fixed, contact, tol):
    """Steps of a simulation in one compiled call, from the state ``start`` = (k, k_ext, h, t, ell,
    e^{-beta age}, clinging's query bounds, the warm start, the last omega_k and its time), through the steps
    of ``schedule`` = (their times t_k, the number of frozen grids of a step, then the grids of every step,
    its frozen ones and the grid of t_k, as concatenated parameter lengths h, ages, lengths ell and weights
    e^{-beta age} (numpy's exp, made beforehand) with the offsets of each grid); ``fixed`` = (ds, the scheme's
    kind, the forces psi, the obstacles, the energy's weights (beta, c1, c2), the push-out's controls).

    A step: the regular step with growth (:func:`~stemsolver.regular.schemes.regular_advance`), the push-out
    (:func:`~stemsolver.pushout.sqp.rounds`) if ``contact``, and the figures of its record (:func:`figures`,
    ``tol`` the push-out's), each part timed by the kernels' clock; without contact omega_k is 0 and Phi and
    mu are empty, as for a record without a push-out.  With clinging, the figures' pass makes the segment
    middles of the step's state, where clinging's first query of the next step is made.  Each push-out starts
    from the warm start and e^{-beta dt} times omega_k of the step before, as
    :meth:`~stemsolver.pushout.sqp.PushOut.given` and :meth:`~stemsolver.pushout.sqp.PushOut.keep` make them
    between push-outs from Python.  Stops after the
    last step, or after the first step that does not end solved (a breakdown) or whose tangents are not
    finite.  Returns :data:`Block`."""
    k, k_ext, h, t, lengths, decay, query, warm, last, last_t = start
    times, frozen = schedule[0], schedule[1]
    ds, kind, psi, shapes, weights, controls = fixed
    d, r, n_steps = k.shape[1], 1 if k.shape[1] == 2 else 3, len(times)
    P_out = [np.empty((0, d)) for _ in range(0)]
    chi_out = [np.empty(0, dtype=np.int64) for _ in range(0)]
    mu_out = [np.empty(0) for _ in range(0)]
    omega_out = [np.empty((0, r)) for _ in range(0)]
    scalars = np.zeros((n_steps, len(SCALARS) + d))
    counts, rounds, made = (0, 0.0, 0.0), 0, 0
    k0, k_ext0, warm_in, last_in, factor_in = k, k_ext, warm, last, 0.0
    status, E_before, diagnosis, finite = sqp.SOLVED, 0.0, sqp.Diagnosis(0.0, 0.0, 0, 0.0, 0.0, 0.0, 0.0), True
    nothing, no_nodes = np.zeros((0, r)), np.empty((0, d))
    at = np.empty((0, d))  # the state's middles, made by the last step's record (the first query makes its own)
    for i in range(n_steps):
        start_clock = monotonic()
        g = i * (frozen + 1)
        end_h, end_age, end_lengths, end_decay = scheduled(schedule, g + frozen)
        first = (lengths, decay)
        grids = (first, frozen_grid(schedule, g, 1, first), frozen_grid(schedule, g, 2, first),
                 frozen_grid(schedule, g, 3, first))
        k0, k_ext0, query, step_counts = regular_advance(k, k_ext, h, t, times[i], ds, kind, grids, psi, query,
                                                         shapes, at)
        advanced = monotonic()
        factor = sqp.factor_since(weights[0], times[i], last_t, last)
        warm_in, last_in, factor_in = warm, last, factor
        if contact:
            done = sqp.rounds(k0, k_ext0, end_lengths, end_decay, end_age, weights, shapes, controls, warm, last,
                              factor)
            status, count, E_before, E_after, J = done.status, done.rounds, done.E_before, done.E_after, done.energy
            omega, k, k_ext, phi, mass, nodes, middles = done.omega, done.k, done.k_ext, done.phi, done.mass, \
                done.P, done.middles
            diagnosis, warm = done.diagnosis, done.active
            if status == sqp.SOLVED and count:
                last, last_t = omega, times[i]
            else:
                last = nothing
        else:
            status, count, E_before, E_after, J = sqp.SOLVED, 0, 0.0, 0.0, 0.0
            omega, k, k_ext = np.zeros((len(k0), r)), k0, k_ext0
            phi, mass, nodes, middles = np.zeros(0), np.zeros(0), no_nodes, no_nodes
        pushed = monotonic()
        P, chi, mu, omega_L2, omega_Linf, mu_mass, k_drift, length, finite, at = figures(
            k, end_lengths, omega, phi, mass, tol, psi[3], nodes, middles)
        P_out.append(P)
        chi_out.append(chi)
        mu_out.append(mu)
        omega_out.append(omega)
        row = (E_before, E_after, omega_L2, omega_Linf, mu_mass, J, float(count), k_drift, length,
               advanced - start_clock, pushed - advanced, float(len(P)), float(len(chi)))
        for q in range(len(SCALARS)):
            scalars[i, q] = row[q]
        for q in range(d):
            scalars[i, len(SCALARS) + q] = P[-1, q]
        counts = (counts[0] + step_counts[0], counts[1] + step_counts[1], counts[2] + step_counts[2])
        rounds += count
        h, t, lengths, decay = end_h, times[i], end_lengths, end_decay
        made = i + 1
        if not finite or status != sqp.SOLVED:
            break
    return Block(made, k, k_ext, query, warm, P_out, chi_out, mu_out, omega_out, scalars[:made], counts,
                 rounds, k0, k_ext0, warm_in, last_in, factor_in, status, E_before, diagnosis, finite)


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
        self.steps_per_call = STEPS_PER_CALL  # the steps of one compiled call in steps() (:meth:`block`)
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
        omega, none = np.zeros((stem.n, 1 if stem.dim == 2 else 3)), np.empty((0, stem.dim))
        nodes, chi, mu, omega_L2, omega_Linf, mu_mass, k_drift, length, _, _ = figures(
            stem.k, stem.lengths, omega, np.zeros(0), np.zeros(0), float(self.push_out.tol), False, none, none)
        return StepRecord(
            step=self.steps_made, t=stem.t, P=nodes, chi=chi, mu=mu, omega=omega.reshape(stem.n) if stem.dim == 2
            else omega, E_before=0.0, E_after=0.0, omega_L2=omega_L2, omega_Linf=omega_Linf, mu_mass=mu_mass,
            energy=0.0, pushout_iterations=0, k_drift=k_drift, length=length, seconds={})

    def step(self) -> StepRecord:
        """Step k from t_{k-1} to t_k: the scheme's regular step (41) with growth (Pex), then the
        push-out (pig) if contact is an effect, in one compiled call; returns the record of the state at
        t_k (:meth:`block` of one step).

        A step after which the run cannot go on sets ``ending``: a breakdown (B) of the push-out
        (its record is the state the push-out reached), or a non-finite tangent (``failed``).
        """
        return self.block(1).record(-1)

    def block(self, size: int) -> StepBlock:
        """Up to ``size`` steps in one compiled call (:func:`block`), fewer when the run reaches T or a step
        sets ``ending`` (the last of the block); the steps made, in order, as a :class:`StepBlock` (none left
        to T: a RuntimeError).  The grids of the steps' times and their weights e^{-beta age}
        (numpy's exp, over all of them at once) are made beforehand (:meth:`schedule`); the operators are
        left as the steps one by one would leave them: the stem, clinging's query bounds, the work counted,
        and the push-out's warm start, last omega_k and the arguments of the last push-out
        (:meth:`~stemsolver.pushout.sqp.PushOut.keep`)."""
        stem, growth, push_out = self.stem, self.growth, self.push_out
        first = self.steps_made
        count = min(size, self.n_steps - first)
        if count < 1:
            raise RuntimeError(f"no step left: the run has made its {self.n_steps} steps to T = {self.options.T:g}")
        times = [min(self.t0 + (first + i) * self.dt, self.options.T) for i in range(1, count + 1)]
        schedule = self.schedule(times)
        bounds = growth.middle_bounds
        start = (stem.k, stem.k_ext, stem.h, float(stem.t), stem.lengths, stem.decay(growth.beta),
                 (bounds.middles, bounds.least)) + push_out.start(stem.dim)
        contact = "contact" in self.effects
        fixed = (float(stem.ds), self.scheme.kind, growth.forces(), growth.field.kernel_shapes) + push_out.constants
        clock = time.perf_counter()
        done = block(start, schedule, fixed, contact, float(push_out.tol))
        elapsed = time.perf_counter() - clock
        made = done.made
        end, decay = self.grid_of_step(schedule, made)
        stem.step_to(done.k, done.k_ext, end, (growth.beta, decay))
        bounds.middles, bounds.least = done.query
        growth.count(*done.counts)
        scalars = dict(zip(SCALARS, done.scalars.T))
        regular, pushout = scalars.pop("seconds_regular"), scalars.pop("seconds_pushout")
        if not KERNEL_CLOCK:  # the whole call is the regular phase
            regular = np.full(made, elapsed / made)
        seconds = {"regular": regular, "pushout": pushout} if contact else {"regular": regular}
        for phase, values in seconds.items():
            self.work.seconds[phase] += float(values.sum())
        scalars.update({count: scalars[count].astype(np.int64) for count in ("pushout_iterations", "nodes", "contacts")})
        steps = StepBlock(step=np.arange(first + 1, first + made + 1), t=schedule[0][:made], P=done.P, chi=done.chi,
                          mu=done.mu, omega=[omega[:, 0] for omega in done.omega] if stem.dim == 2 else done.omega,
                          tip=done.scalars[:, len(SCALARS):], seconds=seconds, **scalars)
        self.steps_made = first + made
        breakdown = None
        if contact:
            self.work.qp_solves += done.rounds
            call = (done.k0, done.k_ext0) + push_out.tail(end.lengths, decay, end.age, done.warm_in, done.last_in,
                                                          done.factor_in)
            breakdown = push_out.keep(stem, call, Kept(done.status, int(done.scalars[-1, 6]), done.E_before,
                                                       done.omega[-1], done.warm, done.diagnosis))
        t_end = times[made - 1]
        if not done.finite:
            self.ending = Status.FAILED, f"non-finite tangent at t = {t_end:.6g}", None
        elif breakdown is not None:
            self.ending = Status.BREAKDOWN, f"t = {t_end:.6g}: {breakdown.message}", {
                "t": t_end, "s": breakdown.s, "node": breakdown.node, "point": breakdown.point.tolist(),
                "row_norm": breakdown.row_norm, "depth": breakdown.depth, "diagnostic": breakdown.message}
        return steps

    def schedule(self, times: list[float]) -> tuple:
        """The schedule of steps to ``times`` (:func:`block`'s): the times, the number of frozen grids a step
        has (the states inside it Psi is frozen at, :meth:`~stemsolver.regular.schemes.Scheme.frozen`,
        none without gravity or clinging), and the grids of each step's frozen times and of its t_k in turn
        (:func:`~stemsolver.problem.stem.grids_at`, their weights by one numpy exp)."""
        stem, beta = self.stem, self.growth.beta
        frozen = len(self.scheme.frozen(0.0, 1.0)) if self.growth.active else 0
        moments, before = [], stem.t
        for t in times:
            moments.extend((self.scheme.frozen(before, t) if frozen else ()) + (t,))
            before = t
        h, age, lengths, offsets = grids_at(np.array(moments), stem.ds, stem.alpha)
        decay = decay_of(age, beta)
        return np.array(times, dtype=float), frozen, h, age, lengths, decay, offsets

    def grid_of_step(self, schedule: tuple, made: int) -> tuple:
        """The :data:`~stemsolver.problem.stem.Grid` of t_k of the ``made``-th step of ``schedule`` (views of
        its arrays) and its weights e^{-beta age}."""
        times, frozen, h, age, lengths, decay, offsets = schedule
        g = made * (frozen + 1) - 1
        part = slice(offsets[g], offsets[g + 1])
        return Grid(float(times[made - 1]), h[part], age[part], lengths[part]), decay[part]

    def blocks(self, until: Callable[[StepRecord], bool] | None = None) -> Iterator[StepBlock]:
        """Advance to T, yielding the steps as blocks (:class:`StepBlock`): step 0 (the initial stem) alone
        first, then ``steps_per_call`` steps a block (:meth:`block`; one a block with a stop condition), the
        last one ending with a breakdown step (not with a failed one); sets ``summary`` at the end.

        ``until``: a stop condition on a record; the run ends with status ``stopped`` after the first
        record for which it is true, before the final time."""
        record = self.record()
        yield StepBlock.of([record])
        size = 1 if until is not None else self.steps_per_call
        while self.ending is None and self.steps_made < self.n_steps:
            if until is not None and until(record):
                self.ending = Status.STOPPED, f"the stop condition held at t = {record.t:.6g}", None
                break
            steps = self.block(size)
            if self.ending is not None and self.ending[0] is not Status.BREAKDOWN:
                steps = steps.head(len(steps) - 1)
            if len(steps):
                if until is not None:
                    record = steps.record(-1)
                yield steps
        status, message, breakdown = self.ending or (Status.COMPLETED, "", None)
        self.summary = RunSummary(status, message, self.steps_made, self.stem.t, tuple(sorted(self.effects)),
                                  self.work.phase_seconds(), self.work.counters(), breakdown)

    def steps(self, until: Callable[[StepRecord], bool] | None = None) -> Iterator[StepRecord]:
        """The records of :meth:`blocks`, one per step: step 0 (the initial stem) first, and the record of a
        breakdown step (not that of a failed one); sets ``summary`` at the end."""
        for steps in self.blocks(until):
            yield from steps.records()

    def run(self, callback: Callable[[StepRecord], None] | None = None,
            until: Callable[[StepRecord], bool] | None = None) -> Run:
        """All the steps: the metrics of each, the record of every ``keep_every``-th and of the
        last; ``callback`` sees each record as it is made, ``until`` is a stop condition (:meth:`blocks`)."""
        columns, records, every = [], [], self.options.keep_every
        for steps in self.blocks(until):
            columns.append(steps.columns())
            made = steps.records() if callback is not None else None  # else only the records kept are made
            for record in made or ():
                callback(record)
            pick = steps.record if made is None else made.__getitem__
            records.extend(pick(i) for i in np.flatnonzero(steps.step % every == 0))
        if steps.step[-1] % every:
            records.append(pick(-1))
        return Run(self.summary, records, joined(columns))


@dataclass
class Run:
    """A finished run: its summary, the records kept (every ``keep_every``-th step and the last,
    :class:`~stemsolver.run.records.StepRecord`) and the metrics of every step, as columns (those of
    :meth:`~stemsolver.run.records.StepBlock.columns`, NaN in a step without the metric)."""

    summary: RunSummary
    records: list[StepRecord]
    metrics: dict[str, np.ndarray]

    def frame(self):
        """The metrics of every step as a pandas DataFrame indexed by ``step`` (columns ``t`` and
        :data:`stemsolver.run.metrics.METRICS`); pandas is imported here only, for a notebook."""
        import pandas as pd

        return pd.DataFrame(self.metrics).set_index("step")

    def curves(self) -> list[tuple[float, np.ndarray]]:
        """(t, P) of the records kept: the time and the nodes of the grown part, (n + 1, d)."""
        return [(record.t, record.P) for record in self.records]


def simulate(scene: Scene, model: Model, options: SolverOptions,
             callback: Callable[[StepRecord], None] | None = None,
             until: Callable[[StepRecord], bool] | None = None) -> Run:
    """Run the model to the final time, or until ``until(record)`` holds (status ``stopped``);
    ``callback`` sees each record as it is made."""
    return Simulation(scene, model, options).run(callback, until)
