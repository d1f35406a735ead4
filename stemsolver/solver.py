"""The operator-splitting scheme of Section 5 (step 2 of the proof of Theorem 1).

One step from t_{k-1} to t_k = t_{k-1} + dt:

1. regular operator (41): k(s) <- R[dt int_0^{s ^ t_{k-1}} Psi d sigma] k(s), with
   Psi of (PSD)/(PSD2) (module :mod:`stemsolver.forces`), by the scheme's step
   (module :mod:`stemsolver.schemes`: Lie, forward Euler, exponential midpoint
   or Strang half steps), which also
2. grows the tip to t_k, new cells continuing the tip direction (Pex);
3. push-out operator (pig), (pig2): module :mod:`stemsolver.pushout`.

``Simulation.steps()`` yields a :class:`~stemsolver.records.StepRecord` per step
(step 0 is the initial stem), so a caller can stream them; ``summary`` is set
when the generator ends.  ``simulate`` runs to the end and keeps the records.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable, Iterator

import numpy as np

from .contact import DistanceField
from .errors import ConfigError
from .forces import GrowthField
from .geometry import rotation_norm
from .model import Model, Scene, SolverOptions, active_effects
from .pushout import PushOut, PushOutStep
from .records import RunSummary, StepRecord
from .schemes import make_scheme
from .stem import Stem


class Simulation:
    """A validated run of the model: iterate ``steps()`` to advance it."""

    def __init__(self, scene: Scene, model: Model, options: SolverOptions):
        scene.validate()
        model.validate()
        self.t0 = scene.stem.birth_time(model.alpha)
        options.validate(self.t0)
        if "clinging" in options.always_compute and model.clinging is None:
            raise ConfigError("solver.always_compute", "asks for clinging but the model has none",
                              "give model.clinging (gamma = 0 for zero strength)")
        self.scene, self.model, self.options = scene, model, options
        self.effects = active_effects(scene, model, options)
        self.scheme = make_scheme(options.scheme)
        self.dt = options.step
        self.field = DistanceField(scene.obstacles, broad_phase="contact" not in options.always_compute)
        self.growth = GrowthField(model, self.effects, self.field, scene.dim)
        self.push_out = PushOut(self.field, model, options, always="contact" in options.always_compute)
        k, h = scene.stem.discretize(options.ds, model.alpha)
        self.stem = Stem(k, h, options.ds, model.alpha)
        scene.check_outside(self.stem.nodes())
        self.n_steps = int(np.ceil((options.T - self.t0) / self.dt - 1e-9))
        self.seconds = {"regular": 0.0, "pushout": 0.0}
        self.qp_solves = 0
        self.summary: RunSummary | None = None

    def _record(self, step: int, out: PushOutStep | None, seconds: dict[str, float]) -> StepRecord:
        stem = self.stem
        nodes = stem.nodes()
        if out is None:
            chi = np.zeros(0, dtype=int)
            mu = np.zeros(0)
            omega = np.zeros(stem.n) if stem.dim == 2 else np.zeros((stem.n, 3))
            E_before = E_after = energy = 0.0
            iterations = 0
        else:
            touching = np.flatnonzero(out.phi <= self.push_out.tol) + 1
            chi = np.union1d(touching, np.flatnonzero(out.mu > 0))
            mu, omega = out.mu[chi], out.omega
            E_before, E_after, energy, iterations = out.E_before, out.E_after, out.energy, out.iterations
        size = rotation_norm(omega)
        return StepRecord(
            step=step, t=stem.t, P=nodes, chi=chi, mu=mu, omega=omega,
            E_before=E_before, E_after=E_after,
            omega_L2=float(np.sqrt(np.sum(size ** 2 * stem.lengths))),
            omega_Linf=float(size.max(initial=0.0)), mu_mass=float(mu.sum()), energy=energy,
            pushout_iterations=iterations,
            k_drift=float(np.abs(np.linalg.norm(stem.k, axis=1) - 1).max()),
            length=float(np.sum(np.linalg.norm(np.diff(nodes, axis=0), axis=1))), seconds=seconds)

    def steps(self) -> Iterator[StepRecord]:
        """Advance to T, yielding one record per step; sets ``summary`` at the end."""
        status, message, breakdown = "completed", "", None
        contact = "contact" in self.effects
        yield self._record(0, None, {})
        step = 0
        for step in range(1, self.n_steps + 1):
            t_new = min(self.t0 + step * self.dt, self.options.T)
            clock = time.perf_counter()
            self.scheme.advance(self.stem, self.growth, t_new)
            seconds = {"regular": time.perf_counter() - clock}
            out = None
            if contact:
                clock = time.perf_counter()
                out = self.push_out(self.stem)
                seconds["pushout"] = time.perf_counter() - clock
                self.qp_solves += out.iterations
            for phase, sec in seconds.items():
                self.seconds[phase] += sec
            if not np.all(np.isfinite(self.stem.k)):
                status, message = "failed", f"non-finite tangent at t = {t_new:.6g}"
                break
            record = self._record(step, out, seconds)
            yield record
            if out is not None and out.breakdown is not None:
                b = out.breakdown
                status, message = "breakdown", f"t = {t_new:.6g}: {b.message}"
                breakdown = {"t": t_new, "s": b.s, "node": b.node, "point": b.point.tolist(),
                             "row_norm": b.row_norm, "depth": b.depth, "diagnostic": b.message}
                break
        self.summary = RunSummary(status, message, step, self.stem.t, tuple(sorted(self.effects)),
                                  self.phase_seconds(), self.counters(), breakdown)

    def counters(self) -> dict[str, int]:
        """The work done so far: QP solves, grad psi evaluations, distance evaluations per obstacle."""
        counters = {"qp_solves": self.qp_solves, "psi_evaluations": self.growth.psi_evaluations}
        counters.update({f"distance_evaluations_{i}": int(c) for i, c in enumerate(self.field.evaluations)})
        counters["distance_evaluations"] = int(self.field.evaluations.sum())
        return counters

    def phase_seconds(self) -> dict[str, float]:
        """Wall time so far of each phase (``regular``, ``pushout``) and of each effect that ran.

        ``gravity`` and ``clinging`` (with its distance queries) are parts of the regular
        phase; ``contact`` is the push-out; elongation has no phase of its own (it enters
        the segment lengths (PP) that every phase uses).
        """
        seconds = dict(self.seconds)
        seconds.update({effect: sec for effect, sec in self.growth.seconds.items() if effect in self.effects})
        if "contact" in self.effects:
            seconds["contact"] = self.seconds["pushout"]
        return seconds


@dataclass
class Run:
    """A finished run: its summary and every step's record."""

    summary: RunSummary
    records: list[StepRecord]


def simulate(scene: Scene, model: Model, options: SolverOptions,
             callback: Callable[[StepRecord], None] | None = None) -> Run:
    """Run the model to the final time; ``callback`` sees each record as it is made."""
    sim = Simulation(scene, model, options)
    records = []
    for record in sim.steps():
        records.append(record)
        if callback is not None:
            callback(record)
    return Run(sim.summary, records)
