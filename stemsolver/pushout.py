"""The push-out operator (pig): rotate the stem out of the obstacles.

At time t_k the grown part [0, t_k] may penetrate an obstacle.  The operator
linearises the problem (mino)-(const3) at the current stem, solves it through
its dual (:mod:`stemsolver.dual`: the multipliers are the measure mu_k on the
contact set, omega follows from (410)), applies the exact rotation (pig)/(k+)
with the scheme's rotation map, and repeats linearise-solve-rotate until the
penetration depth E (Ego) of the grown part is below pushout_tol * ds^2; by
(pen1) each round roughly squares E.

Breakdown (B): when the rows of the penetrating nodes collapse (Remark 5: the
tip meets the boundary perpendicularly with a straight free part) the LDP is
infeasible, or its rotation is out of proportion to the depth it removes.
Lemma 3 bounds the push-out by the penetration, ||omega|| <= 2 C0 E (omes),
(ol2), with C0 finite away from (B); the discrete test is the same ratio: a
round whose largest cumulative rotation |int_0^s omega| exceeds
breakdown_rate * E is a breakdown.  The ratio depends on the configuration
only (for one contact it is the inverse of the integral in (kap) times a lever),
not on ds or on how deep the grid happened to step into the obstacle, so the
threshold between a bounded push-out and a breakdown is the same at every ds.
The push-out then stops with a diagnosis instead of rotating the stem by a
huge angle.

Linearisation range: the rows are the first-order displacement (gomdef), exact
up to O(|int omega|^2) (gom'), (gpg).  A round that asks for a rotation larger
than ``TRUST_TURN`` (a coarse step near (B): its E is O(dt) while its rows are
small) is scaled down to it, and further, by bisection, to where the stem
reaches the boundary, then re-linearised from the rotated stem: a trust region,
so the push-out never turns the stem by more than the obstacle asks.
"""
from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np

from .contact import DistanceField
from .dual import cumulative_rotation, energy, node_reaction, omega_from_mu, working_set
from .geometry import rotation_norm
from .model import Model, SolverOptions
from .schemes import Scheme
from .stem import Stem

TRUST_TURN = 0.25  # rad: the largest rotation one linearised round applies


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
class PushOut:
    """Result of one push-out: omega_k, mu_k and the diagnostics of the step."""

    omega: np.ndarray          # rotation density per segment (n,) or (n, 3)
    mu: np.ndarray             # point masses of mu_k at the nodes 0..n
    phi: np.ndarray            # Phi at the nodes 1..n after the push-out (inf if far)
    iterations: int
    E_before: float
    E_after: float
    energy: float
    breakdown: Breakdown | None = None


def penetration(phi: np.ndarray) -> float:
    """The penetration depth E (Ego): max depth of the nodes inside an obstacle."""
    return float(max(0.0, -phi.min())) if phi.size else 0.0


def push_out(stem: Stem, field: DistanceField, model: Model, options: SolverOptions,
             scheme: Scheme, always: bool = False) -> PushOut:
    """Apply the push-out operator to ``stem`` in place and return omega_k, mu_k, E."""
    ds = options.ds
    tol = options.pushout_tol * ds ** 2
    margin = options.contact_margin * ds
    mu_total = np.zeros(stem.n + 1)
    omega_total = np.zeros_like(stem.k[:, 0]) if stem.dim == 2 else np.zeros_like(stem.k)
    E_before = None
    breakdown = None
    iterations = 0
    start = copy.copy(stem)  # P(t_k-, .): the W of (E33) in the energy is taken at its tangents
    while True:
        nodes = stem.nodes()
        if always and iterations == 0:  # forced: every node with a distance, its nearest obstacle
            phi, normal = field.query(nodes[1:], margin)
            at = np.flatnonzero(np.isfinite(phi))
            phi_c, normal_c = phi[at], normal[at]
        else:  # a constraint per (node, obstacle) within the margin: concave corners need both
            at, phi_c, normal_c = field.near(nodes[1:], margin)
            phi = np.full(stem.n, np.inf)
            np.minimum.at(phi, at, phi_c)
        E = penetration(phi)
        if E_before is None:
            E_before = E
        if E <= tol and not (always and iterations == 0):
            break
        if iterations == options.pushout_max_iter:
            j = int(np.argmin(phi))
            breakdown = Breakdown(
                f"push-out did not reach E <= {tol:.3g} in {iterations} rounds (E = {E:.3g})",
                j + 1, float(stem.start[j] + stem.h[j]), nodes[j + 1], float("nan"), E)
            break
        if at.size == 0:
            break
        iterations += 1
        work, gram, mu = working_set(stem, model, nodes, np.arange(at.size), phi_c, normal_c, at)
        at, phi_c, normal_c = at[work], phi_c[work], normal_c[work]
        deepest = int(np.argmin(phi_c))
        if mu is None:
            breakdown = _diagnose(stem, nodes, at, phi_c, gram, deepest,
                                  "the constraint rows vanish: no rotation moves the penetrating node out (B)")
            break
        mu_nodes, reaction = node_reaction(stem.n, at, mu, normal_c)
        omega = omega_from_mu(stem, model, nodes, mu_nodes, reaction)
        step, step_ext = cumulative_rotation(stem, omega)
        turn = float(max(rotation_norm(step).max(), rotation_norm(step_ext[None])[0]))
        if turn > options.breakdown_rate * E:
            breakdown = _diagnose(
                stem, nodes, at, phi_c, gram, deepest,
                f"the push-out needs a rotation of {turn:.3g} rad to remove a depth E = {E:.3g}, "
                f"{turn / E:.3g} rad per unit depth, beyond breakdown_rate = {options.breakdown_rate:.3g}: "
                f"no small push-out (B)")
            break
        if turn > TRUST_TURN:
            shrink = TRUST_TURN / turn
            shrink *= _trust_fraction(stem, field, scheme, step * shrink, margin, tol)
            omega, mu_nodes, step, step_ext = omega * shrink, mu_nodes * shrink, step * shrink, step_ext * shrink
        stem.k = scheme.apply(stem.k, step)
        stem.k_ext = scheme.apply(stem.k_ext[None], step_ext[None])[0]
        omega_total = omega_total + omega
        mu_total[1:] += mu_nodes
    return PushOut(omega_total, mu_total, phi, iterations, E_before, E, energy(start, model, omega_total), breakdown)


def _trust_fraction(stem: Stem, field: DistanceField, scheme: Scheme, step: np.ndarray, margin: float,
                    tol: float, halvings: int = 30) -> float:
    """The fraction f in (0, 1] of a damped round's rotation ``step`` to apply.

    A round scaled down to ``TRUST_TURN`` has left the range where its rows predict
    the depth: the whole rotation may carry the stem far out of the obstacle.  If it
    does, bisection finds (to 2^-halvings) the least f whose stem is outside up to
    ``tol``, so the round stops where the stem reaches the boundary; else f = 1.
    """
    trial = copy.copy(stem)  # Stem updates reassign its arrays, never write into them

    def depth(f: float) -> float:
        trial.k = scheme.apply(stem.k, f * step)
        return penetration(field.query(trial.nodes()[1:], margin)[0])

    if depth(1.0) > tol:
        return 1.0
    inside, outside = 0.0, 1.0
    for _ in range(halvings):
        f = 0.5 * (inside + outside)
        inside, outside = (f, outside) if depth(f) > tol else (inside, f)
    return outside


def _diagnose(stem, nodes, at, phi, gram, deepest, message) -> Breakdown:
    """The breakdown at the deepest constraint ``deepest`` of the working set (nodes ``at``, depths -phi)."""
    j = int(at[deepest])
    row_norm = float(np.sqrt(max(gram[deepest, deepest], 0.0)))
    return Breakdown(f"{message}; deepest node s = {stem.start[j] + stem.h[j]:.4g} at depth {-phi[deepest]:.3g}, "
                     f"row norm {row_norm:.3g}", j + 1, float(stem.start[j] + stem.h[j]),
                     nodes[j + 1].copy(), row_norm, float(-phi[deepest]))
