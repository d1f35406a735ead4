"""The push-out operator (pig): the minimiser of (mino)-(const3), by SQP on the total rotation.

At time t_k the grown part [0, t_k] of P(t_k-) may penetrate an obstacle.  The
push-out is the rotation field omega_k of least energy (E3)/(E33) whose exact
rotation (pig), (k+) leaves every node outside (module :mod:`stemsolver.dual`).
Each round of the SQP:

1. *constraints*: the pairs (node, obstacle) within the contact margin of the
   iterate P(omega^m), with Phi and the outer normal;
2. *solve*: the QP for the total omega -- the energy of the whole omega, the
   constraints linearised exactly about omega^m -- through its dual; its
   multipliers are mu_k;
3. *limit*: a trust region on the change of the cumulative rotation;
4. *rotate*: P(omega^{m+1}) by (pig) from the tangents of P(t_k-).

It stops on the KKT conditions of the nonlinear discrete problem: feasibility
Phi >= -tol at every node, complementarity |Phi_c| <= tol wherever mu_c > 0,
mu >= 0 (by construction) and a step that moves no node by more than tol, with
tol = pushout_tol * ds^2; stationarity holds at the last linearisation by (410).
omega_k and mu_k are those of the last solve.  Each linearised round squares the
depth, (pen1), (ol3).

Breakdown (B): when the rows of the penetrating nodes collapse (Remark 5: the
tip meets the boundary perpendicularly with a straight free part) the LDP is
infeasible, or its rotation is out of proportion to the depth it removes.
Lemma 3 bounds the push-out by the penetration, ||omega|| <= 2 C0 E (omes),
(ol2), with C0 finite away from (B); the discrete test is the same ratio: a
solve whose largest cumulative rotation |int_0^s omega| exceeds
breakdown_rate * E (E the depth before the push-out) is a breakdown.  The ratio
depends on the configuration only (for one contact it is the inverse of the
integral in (kap) times a lever), not on ds or on how deep the grid happened to
step into the obstacle, so the threshold between a bounded push-out and a
breakdown is the same at every ds.  A push-out that does not reach the KKT
conditions in ``pushout_max_iter`` rounds is a breakdown too, with its residuals.

Trust region: the rows are exact derivatives at omega^m, but a step larger than
``TRUST_TURN`` (a coarse step near (B): its E is O(dt) while its rows are small)
leaves their range.  Such a step is scaled down to ``TRUST_TURN`` and further,
by bisection, to where the stem reaches the boundary, so no round turns the stem
by more than the obstacle asks; the next round re-linearises from there.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .contact import DistanceField
from .dual import Energy, Linearisation, cumulative_rotation, working_set
from .geometry import rotate, rotation_norm
from .model import Model, SolverOptions
from .stem import Stem

TRUST_TURN = 0.25  # rad: the largest change of the cumulative rotation in one round


@dataclass
class Breakdown:
    """Why no small push-out exists, and where."""

    message: str
    node: int
    s: float
    point: np.ndarray
    row_norm: float
    depth: float


@dataclass
class PushOutStep:
    """Result of one push-out: omega_k, mu_k and the diagnostics of the step."""

    omega: np.ndarray          # rotation density per segment (n,) or (n, 3)
    mu: np.ndarray             # point masses of mu_k at the nodes 0..n
    phi: np.ndarray            # Phi at the nodes 1..n after the push-out (inf if far)
    iterations: int
    E_before: float
    E_after: float
    energy: float
    breakdown: Breakdown | None = None


@dataclass
class Constraints:
    """The candidate constraints Phi_c >= 0 at an iterate: one per (node, obstacle) pair."""

    node: np.ndarray      # node index 1..n
    obstacle: np.ndarray  # obstacle index
    phi: np.ndarray
    normal: np.ndarray

    @property
    def key(self) -> np.ndarray:
        """An identity of each pair that survives a change of iterate (for warm starts)."""
        return self.node * 4096 + self.obstacle

    def depth(self) -> float:
        """The penetration depth E (Ego) of the nodes."""
        return penetration(self.phi)


def members(keys: np.ndarray, table: np.ndarray) -> np.ndarray:
    """keys in table, for a sorted table (constraint keys are sorted by node, then obstacle)."""
    at = np.minimum(np.searchsorted(table, keys), max(len(table) - 1, 0))
    return table[at] == keys if len(table) else np.zeros(len(keys), dtype=bool)


def penetration(phi: np.ndarray) -> float:
    """The penetration depth E (Ego): max depth of the nodes inside an obstacle."""
    return float(max(0.0, -phi.min())) if phi.size else 0.0


class PushOut:
    """The push-out operator of a simulation: ``push_out(stem)`` rotates ``stem`` in place.

    It keeps the active constraints of the last push-out to warm-start the
    working set of the next.  ``always``: run the rounds even when nothing
    penetrates (tests compare it with the skipped computation).
    """

    def __init__(self, field: DistanceField, model: Model, options: SolverOptions, always: bool = False):
        self.field, self.model = field, model
        self.tol = options.pushout_tol * options.ds ** 2
        self.margin = options.contact_margin * options.ds
        self.max_iter = options.pushout_max_iter
        self.breakdown_rate = options.breakdown_rate
        self.always = always
        self.warm = np.zeros(0, dtype=np.int64)

    def constraints(self, nodes: np.ndarray, margin: float) -> Constraints:
        """The pairs (node, obstacle) with Phi < ``margin`` at the nodes 1..n."""
        at, obstacle, phi, normal = self.field.near(nodes[1:], margin)
        return Constraints(at + 1, obstacle, phi, normal)

    def __call__(self, stem: Stem) -> PushOutStep:
        start_k, start_ext = stem.k, stem.k_ext
        energy = Energy(stem, self.model)
        nodes = start_nodes = stem.nodes()
        cons = self.constraints(nodes, self.margin)
        E_before = cons.depth()
        omega = np.zeros_like(start_k[:, 0]) if stem.dim == 2 else np.zeros_like(start_k)
        mu = np.zeros(len(cons.phi))
        if E_before <= self.tol and not self.always:
            return self._result(stem, cons, cons, mu, omega, energy, 0, E_before)
        Omega = np.zeros_like(omega)
        for iterations in range(1, self.max_iter + 1):
            lin = Linearisation(energy, nodes, stem.k, Omega)
            b = lin.displacement(omega, cons.node, cons.normal) - cons.phi
            warm = np.flatnonzero(members(cons.key, self.warm))
            work, gram, mu = working_set(lin, cons.node, cons.normal, b, warm)
            if mu is None:
                return self._breakdown(stem, cons, work, gram, omega, energy, iterations, E_before,
                                       "the constraint rows vanish: no rotation moves the penetrating node out (B)")
            target = lin.rotation(mu[work], cons.node[work], cons.normal[work])
            turn = _turn(target, energy.lengths)
            if turn > self.breakdown_rate * E_before:
                return self._breakdown(
                    stem, cons, work, gram, omega, energy, iterations, E_before,
                    f"the push-out needs a rotation of {turn:.3g} rad to remove a depth E = {E_before:.3g}, "
                    f"{turn / E_before:.3g} rad per unit depth, beyond breakdown_rate = {self.breakdown_rate:.3g}: "
                    f"no small push-out (B)")
            step = self._limit(stem, start_k, omega, target - omega, cons.depth())
            omega = omega + step
            Omega, Omega_tip = cumulative_rotation(omega, energy.lengths)
            stem.k, stem.k_ext = rotate(start_k, Omega), rotate(start_ext[None], Omega_tip[None])[0]
            moved_nodes = stem.nodes()
            moved = float(np.abs(moved_nodes - nodes).max())
            nodes, solved = moved_nodes, cons
            # every pair within the margin of P(t_k-) stays a candidate however far the iterate moved
            cons = self.constraints(nodes, self.margin + float(np.abs(nodes - start_nodes).max()))
            self.warm = solved.key[mu > 0]  # the next round starts from this round's active set
            residuals = self._kkt(cons, solved, mu, moved)
            if max(residuals.values()) <= self.tol:
                return self._result(stem, cons, solved, mu, omega, energy, iterations, E_before)
        j = int(cons.node[np.argmin(cons.phi)]) if cons.phi.size else stem.n
        text = ", ".join(f"{name} {value:.3g}" for name, value in residuals.items())
        return self._result(stem, cons, solved, mu, omega, energy, iterations, E_before, Breakdown(
            f"push-out did not reach the KKT conditions to {self.tol:.3g} in {iterations} rounds ({text})",
            j, float(stem.start[j - 1] + stem.h[j - 1]), nodes[j].copy(), float("nan"), cons.depth()))

    def _kkt(self, cons: Constraints, solved: Constraints, mu: np.ndarray, moved: float) -> dict[str, float]:
        """Residuals of the nonlinear KKT conditions at the new iterate: infeasibility (the depth E),
        complementarity (the largest |Phi_c| where mu_c > 0) and the last step (node displacement)."""
        active = solved.key[mu > 0]
        where = members(cons.key, active)
        gap = np.abs(cons.phi[where]).max(initial=0.0)
        if np.count_nonzero(where) < active.size:  # an active pair left the margin: far from complementary
            gap = np.inf
        return {"infeasibility": cons.depth(), "complementarity": gap, "step": moved}

    def _limit(self, stem: Stem, start_k: np.ndarray, omega: np.ndarray, step: np.ndarray,
               depth_now: float) -> np.ndarray:
        """The trust region: ``step`` if its cumulative rotation is at most TRUST_TURN; else scaled
        down to it and, if the iterate penetrates (``depth_now`` > tol) and the whole scaled step
        carries it out of the obstacles, by bisection (to 2^-30) to the least fraction whose stem
        is outside up to tol."""
        turn = _turn(step, stem.lengths)
        if turn <= TRUST_TURN:
            return step
        step = step * (TRUST_TURN / turn)

        def depth(f: float) -> float:
            Omega = cumulative_rotation(omega + f * step, stem.lengths)[0]
            trial = stem.with_tangents(rotate(start_k, Omega))
            return penetration(self.field.query(trial.nodes()[1:], self.margin)[0])

        if depth_now <= self.tol or depth(1.0) > self.tol:
            return step
        inside, outside = 0.0, 1.0
        for _ in range(30):
            f = 0.5 * (inside + outside)
            inside, outside = (f, outside) if depth(f) > self.tol else (inside, f)
        return outside * step

    def _result(self, stem, cons, solved, mu, omega, energy, iterations, E_before, breakdown=None) -> PushOutStep:
        phi = np.full(stem.n, np.inf)
        np.minimum.at(phi, cons.node - 1, cons.phi)
        mass = np.zeros(stem.n + 1)
        np.add.at(mass, solved.node, mu)
        self.warm = solved.key[mu > 0]
        return PushOutStep(omega, mass, phi, iterations, E_before, cons.depth(), energy(omega), breakdown)

    def _breakdown(self, stem, cons, work, gram, omega, energy, iterations, E_before, message) -> PushOutStep:
        """The breakdown at the deepest constraint of the working set, at the current iterate."""
        deepest = work[int(np.argmin(cons.phi[work]))]
        row = int(np.flatnonzero(work == deepest)[0])
        row_norm = float(np.sqrt(max(gram[row, row], 0.0))) if gram.size else 0.0
        j = int(cons.node[deepest])
        s = float(stem.start[j - 1] + stem.h[j - 1])
        depth = float(-cons.phi[deepest])
        found = Breakdown(f"{message}; deepest node s = {s:.4g} at depth {depth:.3g}, row norm {row_norm:.3g}",
                          j, s, stem.nodes()[j].copy(), row_norm, depth)
        return self._result(stem, cons, cons, np.zeros(len(cons.phi)), omega, energy, iterations, E_before, found)


def _turn(omega: np.ndarray, lengths: np.ndarray) -> float:
    """The largest |int_0^s omega| over the grown part: the most any tangent turns."""
    inner, tip = cumulative_rotation(omega, lengths)
    return float(max(rotation_norm(inner).max(), rotation_norm(tip[None])[0]))
