"""The push-out operator (pig): the minimiser of (mino)-(const3), by SQP on the total rotation.

At time t_k the grown part [0, t_k] of P(t_k-) may penetrate an obstacle.  The
push-out is the rotation field omega_k of least energy (E3)/(E33) whose exact
rotation (pig), (k+) leaves every node outside (module :mod:`stemsolver.pushout.dual`).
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

First iterate.  The QP's Hessian is the energy alone (no curvature of the
constraints), so from omega = 0 the rounds converge linearly.  The push-out
starts instead from the previous push-out's omega_k times e^{-beta dt}: the
weights e^{beta (t - s)} of (E3)/(E33) grow by e^{beta dt} over the step dt, and
by (410) omega_k carries their inverse.  It is the same problem and the same
stop, from a better first iterate; it starts from omega = 0 (cold) when the
contact set has changed (a pair active at the previous push-out is no candidate
now).  A first iterate that turns a tangent by more than ``TRUST_TURN`` is a step
from omega = 0 beyond the trust region and is scaled into it, as a round's step
is (where a vine winds round an obstacle it turns the stem by a little more).

Breakdown (B): when the rows of the penetrating nodes collapse (Remark 5: the
tip meets the boundary perpendicularly with a straight free part) the LDP is
infeasible, or its rotation is out of proportion to the depth it removes.
Lemma 3 bounds the push-out by the penetration, ||omega|| <= 2 C0 E (omes),
(ol2), with C0 finite away from (B); the discrete test is the same ratio: a
solve whose largest cumulative rotation |int_0^s omega| exceeds
breakdown_rate * E (E the depth before the push-out) is a breakdown; the
rotation tested is the round's target, the total omega of the QP, whichever the
first iterate (warm or cold).  The ratio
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

Compiled: the whole push-out is one kernel, :func:`rounds`, whose loop reads
``constraints``, ``solve``, ``limit`` and ``iterate`` (the rotation (pig)) and stops on
:func:`kkt`; the thin ones are inlined into it (:mod:`stemsolver.compiled.jit`).  One pass,
:func:`proposal`, makes the round's whole step and the largest turns of the target
and of the step, so ``limit`` runs only for a step beyond the trust region.  ``iterate``
makes in a few loops over the segments everything a round reads off the new iterate:
the turned tangents, the nodes and the step of the round (the blocks' boxes of the
broad phase only P(t_k-) and a trial of the trust region need); the cosine and
sine of each angle come by angle addition from those of the last iterate, whose
angles differ little (:func:`~stemsolver.geometry.vectors.near_turns`), so the
pass has no trigonometry, and only the loops that must carry a running sum carry one;
P(t_k-) itself, omega = 0, is :func:`at_rest`, without angles.  The rows of the linearisation (:func:`rows`) are made only at an
iterate that is solved at, and only in space: in the plane they are the nodes and
the middles the iterate's pass writes.  The distances: at P(t_k-) those of the blocks the
broad phase keeps, each with a lower bound of Phi per node and obstacle (Phi
where it was evaluated, the bound over the block's box elsewhere); at a later
iterate Phi is evaluated only where that bound, less the distance the nodes
moved since (Phi is 1-Lipschitz), is below the margin, so the depth and every
candidate are exact and the far nodes cost nothing (:func:`next_constraints`);
that distance, the travel (sqrt(d) times the sum of the rounds' steps, a bound of
how far any node moved since P(t_k-)), also widens the candidates' margin, so a
pair within the margin of P(t_k-) stays a candidate however far the iterate went.
The obstacles are
packed into arrays (:class:`~stemsolver.shapes.ShapeArrays`: a shape code and a
row of parameters per primitive, a union the list of its primitives), so every
shape is evaluated inside the loop.  A simulation calls ``rounds`` inside its compiled
call (:func:`stemsolver.run.solver.block`, a block of steps, which carries the warm start
and the last omega_k from each push-out to the next and hands the last push-out's
:data:`Outcome` fields to :meth:`PushOut.keep`), ``PushOut(stem)`` from Python, which hands
its :data:`Outcome` to :meth:`PushOut.keep`: it keeps the warm start
of the working set, the active pairs (node, obstacle) of that push-out, its omega_k,
the next first iterate, and the arguments of its rounds, from which the last program
and the diagnosis are made again when asked for (:meth:`PushOut.again`).  The plane
and space differ only in the width of the rotation ((n, 1) or (n, 3)), which picks the
branches when the rounds run: one compiled push-out serves both.
"""
from __future__ import annotations

import math
from collections import namedtuple
from dataclasses import dataclass

import numpy as np

from ..compiled.jit import kernel
from ..geometry.vectors import near_turns, node_sums, plane_turned, rodrigues, segment_middles
from ..shapes.field import DistanceField, block_bounds, bounded_pairs, pairs_below
from ..problem.model import Model, SolverOptions
from ..problem.stem import Stem
from .dual import constraint_sums, energy, metric_of, segment_rows_space, working_set

TRUST_TURN = 0.25  # rad: the largest change of the cumulative rotation in one round
PAIRS = 4096  # key of a pair (node, obstacle): node * PAIRS + obstacle
SOLVED, ROWS_VANISH, TOO_LARGE, NOT_REACHED = range(4)  # how the rounds end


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


#: The last linearised program of a push-out: min J(omega) s.t. a_c . omega >= b_c on the candidates
#: (node, normal) with the rows at the iterate of tangents k, solved by mu on the working set ``work``
#: (mu = 0 off it).
Program = namedtuple("Program", ("k", "node", "normal", "b", "work", "mu"))

#: The diagnostics of a push-out: the largest turn of the last target (the (B) test), and where the
#: rounds ended badly, the row norm, node and depth of the deepest working constraint (or, when the KKT
#: conditions were not reached, of the deepest candidate); the KKT residuals of the last round.
Diagnosis = namedtuple("Diagnosis", ("turn", "row_norm", "node", "depth", "infeasibility", "complementarity",
                                     "step"))

#: The outcome of a push-out, what a simulation keeps of it every step: how the rounds ended
#: (SOLVED, ROWS_VANISH, TOO_LARGE, NOT_REACHED), their number and whether they started warm, E (Ego)
#: before and after, J(omega_k), omega_k (n, r), the turned tangents k and extension k_ext, Phi at the
#: nodes 1..n and the masses of mu_k at the nodes 0..n, the keys of the pairs with mu_c > 0 (the next
#: warm start).
Outcome = namedtuple("Outcome", ("status", "rounds", "warm", "E_before", "E_after", "energy", "omega", "k", "k_ext",
                                 "phi", "mass", "active"))
#: What :func:`rounds` returns: the :data:`Outcome`'s fields, the nodes P of the turned tangents and in the
#: plane their segment middles (those of the last :data:`Iterate`: empty, (0, d), where it made none), the
#: last :data:`Program` and the :data:`Diagnosis`.
Rounds = namedtuple("Rounds", Outcome._fields + ("P", "middles", "program", "diagnosis"))

#: What :func:`iterate` returns: the turned tangents k and extension k_ext, the nodes P, the step
#: (largest |P - last| over the entries), ``turns``: the angles of the iterate with their cosines
#: and sines, the reference of the next iterate and what :func:`rows` reads in space, and in the plane
#: the segment middles M (n, 2), the plane's rows D (:mod:`stemsolver.pushout.dual`); empty, (0, d),
#: where no pass made them (in space, and at P(t_k-)); ``turn``: the largest of the angles, at the
#: middles and the tip, :func:`largest_turn` of omega (the number itself: the same sums).
Iterate = namedtuple("Iterate", ("k", "k_ext", "P", "step", "turns", "middles", "turn"))


def penetration(phi: np.ndarray) -> float:
    """The penetration depth E (Ego): max depth of the nodes inside an obstacle."""
    return float(depth(phi))


@kernel
def depth(phi):
    """The penetration depth E (Ego) of Phi at the nodes: max(0, -min Phi)."""
    return max(0.0, -phi.min()) if len(phi) else 0.0


@kernel
def pair_keys(node, obstacle):
    """The key node * PAIRS + obstacle of each pair (node, obstacle)."""
    key = np.empty(len(node), dtype=np.int64)
    for c in range(len(node)):
        key[c] = node[c] * PAIRS + obstacle[c]
    return key


@kernel
def active_keys(node, obstacle, mu):
    """The keys (:func:`pair_keys`) of the pairs with mu_c > 0, in their order."""
    count = 0
    for c in range(len(mu)):
        count += mu[c] > 0
    key = np.empty(count, dtype=np.int64)
    at = 0
    for c in range(len(mu)):
        if mu[c] > 0:
            key[at] = node[c] * PAIRS + obstacle[c]
            at += 1
    return key


@kernel(inline=True)
def members(keys, table):
    """keys in table, for a sorted table (constraint keys are sorted by node, then obstacle): a
    bisection per key, in numbers."""
    found = np.empty(len(keys), dtype=np.bool_)
    for c in range(len(keys)):
        lo, hi = 0, len(table)
        while lo < hi:
            mid = (lo + hi) // 2
            if table[mid] < keys[c]:
                lo = mid + 1
            else:
                hi = mid
        found[c] = lo < len(table) and table[lo] == keys[c]
    return found


@kernel(inline=True)
def running_turn(total, most, u):
    """One segment of :func:`largest_turn` in the plane: the running sum of ell omega with the
    segment's u = ell_l omega_l, and the largest squared |Omega| at a middle so far."""
    total += u
    return total, max(most, (total - u / 2) ** 2)


@kernel(inline=True)
def running_turn_space(t0, t1, t2, most, u0, u1, u2):
    """:func:`running_turn` in space, the sum and u as three numbers."""
    t0, t1, t2 = t0 + u0, t1 + u1, t2 + u2
    return t0, t1, t2, max(most, 0.0 + (t0 - u0 / 2) ** 2 + (t1 - u1 / 2) ** 2 + (t2 - u2 / 2) ** 2)


@kernel
def largest_turn(omega, ell):
    """The largest |int_0^s omega| over the grown part: the most any tangent turns."""
    n, r = omega.shape
    most = 0.0
    if r == 1:  # in the plane the running sum is a number
        total = 0.0
        for l in range(n):
            total, most = running_turn(total, most, omega[l, 0] * ell[l])
        return np.sqrt(max(most, total ** 2))
    t0 = t1 = t2 = 0.0  # in space
    for l in range(n):
        t0, t1, t2, most = running_turn_space(t0, t1, t2, most, omega[l, 0] * ell[l], omega[l, 1] * ell[l],
                                              omega[l, 2] * ell[l])
    return np.sqrt(max(most, 0.0 + t0 ** 2 + t1 ** 2 + t2 ** 2))


@kernel
def proposal(omega, target, ell):
    """A round's whole step in one pass: omega + (target - omega), and the largest turns
    (:func:`largest_turn`) of the target (the breakdown test) and of the step target - omega
    (the trust region of :func:`limit`)."""
    n, r = omega.shape
    out = np.empty((n, r))
    most, most_step = 0.0, 0.0
    if r == 1:
        total = total_step = 0.0
        for l in range(n):
            step = target[l, 0] - omega[l, 0]
            out[l, 0] = omega[l, 0] + step
            total, most = running_turn(total, most, target[l, 0] * ell[l])
            total_step, most_step = running_turn(total_step, most_step, step * ell[l])
        return out, np.sqrt(max(most, total ** 2)), np.sqrt(max(most_step, total_step ** 2))
    t0 = t1 = t2 = s0 = s1 = s2 = 0.0
    for l in range(n):
        d0, d1, d2 = target[l, 0] - omega[l, 0], target[l, 1] - omega[l, 1], target[l, 2] - omega[l, 2]
        out[l, 0], out[l, 1], out[l, 2] = omega[l, 0] + d0, omega[l, 1] + d1, omega[l, 2] + d2
        t0, t1, t2, most = running_turn_space(t0, t1, t2, most, target[l, 0] * ell[l], target[l, 1] * ell[l],
                                              target[l, 2] * ell[l])
        s0, s1, s2, most_step = running_turn_space(s0, s1, s2, most_step, d0 * ell[l], d1 * ell[l], d2 * ell[l])
    return (out, np.sqrt(max(most, 0.0 + t0 ** 2 + t1 ** 2 + t2 ** 2)),
            np.sqrt(max(most_step, 0.0 + s0 ** 2 + s1 ** 2 + s2 ** 2)))


@kernel
def no_turns(n):
    """The reference of an iterate that starts from P(t_k-): every angle 0, its cosine 1 and sine 0
    (n segments and the tip, (n + 1, 3))."""
    turns = np.empty((n + 1, 3))
    for l in range(n + 1):
        turns[l, 0], turns[l, 1], turns[l, 2] = 0.0, 1.0, 0.0
    return turns


@kernel(inline=True)
def at_rest(k0, k_ext0, ell):
    """P(t_k-) as an :data:`Iterate` (omega = 0): the tangents k0 and extension k_ext0 unturned, their
    nodes, step 0 and the turns of :func:`no_turns` -- what :func:`iterate` gives for omega = 0,
    without its angles, and without the plane's middles (:func:`rows` makes them if a round solves at
    P(t_k-), a cold start)."""
    return Iterate(k0, k_ext0, node_sums(k0, ell), 0.0, no_turns(len(k0)), np.empty((0, k0.shape[1])), 0.0)


@kernel(inline=True)
def iterate(k0, k_ext0, ell, omega, last, ref):
    """The iterate P(omega) and everything a round reads off it, in a few loops over the segments.

    - (pig), (k+): the tangents k of P(t_k-) (k0) and the extension turned by the
      cumulative rotation Omega = int_0^s omega at the segment middles and at the tip,
      the cosine and sine of each angle (|Omega| in space) by angle addition from those of
      the reference iterate ``ref`` (:func:`~stemsolver.geometry.vectors.near_turns`; a round
      changes every angle a little), so the pass needs no trigonometry;
    - the nodes P, and the largest |P - last| over all entries: the step of a round (the stop
      test, and the travel of the distances' bounds);
    - in the plane the segment middles M_l = P_l + ell_l k_l / 2, which are the plane's rows D.

    The plane or space is the dimension of k0, a value at run time (k0 is a 2D array in both), so
    both branches are compiled with :func:`rounds` (``iterate_space`` too for a planar run); each run
    executes one.  ``ref`` and the returned ``turns``: (n + 1, 3), per segment and for the tip the
    angle, its cosine and sine (:func:`no_turns` for P(t_k-)).  Returns an :data:`Iterate`; the rows
    of the linearisation at the iterate are :func:`rows`, made only for an iterate that is solved at.
    """
    if k0.shape[1] == 2:
        return iterate_plane(k0, k_ext0, ell, omega, last, ref)
    return iterate_space(k0, k_ext0, ell, omega, last, ref)


@kernel(inline=True)
def iterate_arrays(n, d):
    """The arrays an iterate of n segments fills: k (n, d), P (n + 1, d) with P_0 = 0 and its turns
    (n + 1, 3)."""
    P = np.empty((n + 1, d))  # only the first row needs zeros: the loop fills the rest
    for q in range(d):
        P[0, q] = 0.0
    return np.empty((n, d)), P, np.empty((n + 1, 3))


@kernel
def iterate_plane(k0, k_ext0, ell, omega, last, ref):
    """:func:`iterate` in the plane, in four loops over the segments: the angles Omega (a running sum),
    their cosines and sines (:func:`~stemsolver.geometry.vectors.near_turns`), the turned tangents (element
    by element), then the nodes, the middles and the step (running sums, one running maximum per
    coordinate).  The loops that carry a sum hold only the sums."""
    n = len(k0)
    k, P, turns = iterate_arrays(n, 2)
    M = np.empty((n, 2))
    total = most = 0.0
    for l in range(n):
        turn = omega[l, 0] * ell[l]
        total += turn
        middle = total - turn / 2
        turns[l, 0] = middle
        most = max(most, abs(middle))
    turns[n, 0] = total
    near_turns(turns, ref)
    for l in range(n):
        k[l, 0], k[l, 1] = plane_turned(turns[l, 1], turns[l, 2], k0[l, 0], k0[l, 1])
    step_x, step_y = max(0.0, abs(0.0 - last[0, 0])), abs(0.0 - last[0, 1])
    x = y = 0.0
    for l in range(n):
        u, v = ell[l] * k[l, 0], ell[l] * k[l, 1]
        M[l, 0], M[l, 1] = x + u / 2, y + v / 2
        x, y = x + u, y + v
        P[l + 1, 0], P[l + 1, 1] = x, y
        step_x, step_y = max(step_x, abs(x - last[l + 1, 0])), max(step_y, abs(y - last[l + 1, 1]))
    k_ext = np.empty(2)
    k_ext[0], k_ext[1] = plane_turned(turns[n, 1], turns[n, 2], k_ext0[0], k_ext0[1])
    return Iterate(k, k_ext, P, max(step_x, step_y), turns, M, max(most, abs(total)))


@kernel
def iterate_space(k0, k_ext0, ell, omega, last, ref):
    """:func:`iterate` in space, in the loops of :func:`iterate_plane`; the angle of a segment is
    theta = |Omega_l|, and the tangents are turned by Rodrigues' formula from Omega at the middles."""
    n = len(k0)
    k, P, turns = iterate_arrays(n, 3)
    middle = np.empty((n + 1, 3))  # Omega at the segment middles and at the tip
    t0 = t1 = t2 = 0.0
    for l in range(n):
        u0, u1, u2 = omega[l, 0] * ell[l], omega[l, 1] * ell[l], omega[l, 2] * ell[l]
        t0, t1, t2 = t0 + u0, t1 + u1, t2 + u2
        middle[l, 0], middle[l, 1], middle[l, 2] = t0 - u0 / 2, t1 - u1 / 2, t2 - u2 / 2
    middle[n, 0], middle[n, 1], middle[n, 2] = t0, t1, t2
    most = 0.0
    for l in range(n + 1):
        theta = math.sqrt(middle[l, 0] ** 2 + middle[l, 1] ** 2 + middle[l, 2] ** 2)
        turns[l, 0] = theta
        most = max(most, theta)
    near_turns(turns, ref)  # for the rotation and its Jacobian
    for l in range(n):
        k[l, 0], k[l, 1], k[l, 2] = rodrigues(middle[l, 0], middle[l, 1], middle[l, 2], turns[l, 0], turns[l, 1],
                                              turns[l, 2], k0[l, 0], k0[l, 1], k0[l, 2])
    step_x, step_y, step_z = max(0.0, abs(0.0 - last[0, 0])), abs(0.0 - last[0, 1]), abs(0.0 - last[0, 2])
    x = y = z = 0.0
    for l in range(n):
        x, y, z = x + ell[l] * k[l, 0], y + ell[l] * k[l, 1], z + ell[l] * k[l, 2]
        P[l + 1, 0], P[l + 1, 1], P[l + 1, 2] = x, y, z
        step_x, step_y = max(step_x, abs(x - last[l + 1, 0])), max(step_y, abs(y - last[l + 1, 1]))
        step_z = max(step_z, abs(z - last[l + 1, 2]))
    k_ext = np.empty(3)
    k_ext[0], k_ext[1], k_ext[2] = rodrigues(t0, t1, t2, turns[n, 0], turns[n, 1], turns[n, 2], k_ext0[0],
                                             k_ext0[1], k_ext0[2])
    return Iterate(k, k_ext, P, max(max(step_x, step_y), step_z), turns, np.empty((0, 3)), most)


@kernel
def rows(it, ell, omega):
    """The rows C (n + 1, r, d) and D (n, r, d) of the linearisation at the iterate ``it`` of omega
    (:mod:`stemsolver.pushout.dual`): in the plane the iterate's nodes and middles themselves (views,
    no pass; the middles of P(t_k-) made here), in space from its tangents, Omega at the segment
    middles and the cosine and sine of |Omega| the iterate took for (pig)."""
    k = it.k
    (n, d), r = k.shape, omega.shape[1]
    if r == 1:
        M = segment_middles(k, ell) if len(it.middles) == 0 else it.middles
        return it.P.reshape((n + 1, 1, d)), M.reshape((n, 1, d))
    C, D = np.empty((n + 1, r, d)), np.empty((n, r, d))
    for e in range(r):
        for q in range(d):
            C[0, e, q] = 0.0
    t0 = t1 = t2 = 0.0
    run = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    for l in range(n):
        u0, u1, u2 = omega[l, 0] * ell[l], omega[l, 1] * ell[l], omega[l, 2] * ell[l]
        t0, t1, t2 = t0 + u0, t1 + u1, t2 + u2
        run = segment_rows_space(C, D, l, run, k, ell, t0 - u0 / 2, t1 - u1 / 2, t2 - u2 / 2, it.turns[l, 1],
                                 it.turns[l, 2])
    return C, D


@kernel
def past_root(at):
    """at + 1, in place: the nodes of the points of nodes[1:] (which the distance queries number from 0)."""
    for c in range(len(at)):
        at[c] += 1
    return at


@kernel(inline=True)
def first_constraints(nodes, margin, shapes):
    """The candidate constraints Phi_c >= 0 at an iterate by the broad phase: every pair (node j,
    obstacle i) with Phi_i(P_j) < margin at the nodes 1..n, sorted by node, then obstacle: (j, i, Phi,
    n), by the boxes of the blocks of nodes 1..n; with ``seen`` (n, n_obs),
    a lower bound of Phi_i(P_j) at the nodes 1..n for every obstacle (Phi where it was evaluated, the
    broad phase's bound elsewhere), and its least value over each block (what :func:`next_constraints`
    starts from at P(t_k-))."""
    offsets, kinds, params, evaluations = shapes
    lo, hi = block_bounds(nodes[1:])
    at, obstacle, phi, normal, seen, least = bounded_pairs(nodes[1:], lo, hi, margin, offsets, kinds, params,
                                                           evaluations)
    return past_root(at), obstacle, phi, normal, seen, least


@kernel(inline=True)
def next_constraints(nodes, travel, seen, least, margin, shapes):
    """:func:`first_constraints` at an iterate whose nodes moved by at most ``travel`` since P(t_k-) (the
    sum of sqrt(d) times each round's step): Phi evaluated only where the bound of ``seen`` less the
    distance moved since is below the margin (Phi is 1-Lipschitz, :func:`~stemsolver.shapes.field.pairs_below`),
    so the depth and every candidate are exact.  :func:`rounds` widens the margin by ``travel``, so
    every pair within the margin of P(t_k-) stays a candidate however far the iterate moved."""
    offsets, kinds, params, evaluations = shapes
    at, obstacle, phi, normal = pairs_below(nodes[1:], seen, least, travel, margin, offsets, kinds, params,
                                            evaluations)
    return past_root(at), obstacle, phi, normal


@kernel(inline=True)
def solve(C, D, metric, ell, omega, node, obstacle, phi, normal, warm):
    """The QP of one round for the total omega, rows linearised at the iterate: a_c . omega >= b_c
    with b_c = a_c . omega^m - Phi_c, warm-started from the pairs in ``warm`` (sorted keys); a . omega^m
    and the factors of the Gram matrix come from one pass (:func:`~stemsolver.pushout.dual.constraint_sums`).
    Returns b and the result of :func:`~stemsolver.pushout.dual.working_set` (its omega is the target
    of the round)."""
    b, y, z = constraint_sums(C, D, metric, ell, omega, node, normal)
    for c in range(len(b)):
        b[c] -= phi[c]
    return (b,) + working_set(C, D, metric, node, normal, b, y, z, members(pair_keys(node, obstacle), warm), phi)


@kernel(inline=True)
def within_trust_region(step, ell):
    """``step`` scaled by TRUST_TURN / its largest turn where that exceeds TRUST_TURN (the cumulative
    rotation is linear in omega, so the scaled step turns no tangent by more than TRUST_TURN), and
    whether it was scaled."""
    turn = largest_turn(step, ell)
    if turn <= TRUST_TURN:
        return step, False
    return step * (TRUST_TURN / turn), True


@kernel(inline=True)
def limit(k0, k_ext0, ell, omega, step, depth_now, shapes, margin, tol, ref):
    """The trust region: ``step`` if its cumulative rotation is at most TRUST_TURN; else scaled
    down to it and, if the iterate penetrates (``depth_now`` > tol) and the whole scaled step
    carries it out of the obstacles, by bisection (to 2^-30) to the least fraction whose stem
    is outside up to tol (``ref``: the turns of the iterate omega)."""
    step, scaled = within_trust_region(step, ell)
    if not scaled or depth_now <= tol:
        return step
    inside, outside, f = 0.0, 1.0, 1.0  # the first trial is the whole scaled step (1 * step is step)
    for trial in range(31):
        if trial_depth(k0, k_ext0, ell, omega + f * step, shapes, margin, ref) > tol:
            if trial == 0:
                return step
            inside = f
        else:
            outside = f
        f = 0.5 * (inside + outside)
    return outside * step


@kernel(inline=True)
def trial_depth(k0, k_ext0, ell, omega, shapes, margin, ref):
    """The penetration depth E of the stem turned by omega (a trial of the trust region)."""
    n, d = k0.shape
    zero = np.zeros((n + 1, d))
    trial = iterate(k0, k_ext0, ell, omega, zero, ref)
    return depth(first_constraints(trial.P, margin, shapes)[2])


@kernel(inline=True)
def kkt(phi, key, active, moved):
    """Residuals of the nonlinear KKT conditions at the new iterate: infeasibility (the depth E),
    complementarity (the largest |Phi_c| where mu_c > 0; inf if an active pair left the margin)
    and the last step (node displacement).  ``key`` of the candidates, ``active`` the sorted keys
    of the pairs with mu_c > 0."""
    where = members(key, active)
    gap = 0.0
    for c in np.flatnonzero(where):
        gap = max(gap, abs(phi[c]))
    if np.count_nonzero(where) < len(active):
        gap = np.inf
    return depth(phi), gap, moved


@kernel
def per_node(n, node, phi, solved, mu):
    """Phi at the nodes 1..n (the nearest obstacle; inf off the candidates) and the point masses
    of mu_k at the nodes 0..n."""
    nearest = np.full(n, np.inf)
    for c in range(len(node)):
        nearest[node[c] - 1] = min(nearest[node[c] - 1], phi[c])
    mass = np.zeros(n + 1)
    for c in range(len(solved)):
        mass[solved[c]] += mu[c]
    return nearest, mass


@kernel
def factor_since(beta, t, last_t, last):
    """e^{-beta (t - t')} of the last push-out's omega_k at t' (``last``), the factor of the next first
    iterate (:func:`first_iterate`); 0 without one (``last`` empty)."""
    return math.exp(-beta * (t - last_t)) if len(last) else 0.0


@kernel(inline=True)
def first_iterate(last, factor, n):
    """The first iterate of a push-out of n segments: the last push-out's omega_k (``last``) times
    ``factor`` = e^{-beta dt}, with zeros on the segments grown since; empty (a cold start) when
    there is none (``last`` empty)."""
    r = last.shape[1]
    if len(last) == 0:
        return np.zeros((0, r))
    start = np.zeros((n, r))
    for l in range(min(n, len(last))):
        for e in range(r):
            start[l, e] = factor * last[l, e]
    return start


@kernel(inline=True)
def warm_start(start, ell, key, warm):
    """Whether the push-out starts from ``start`` (the previous push-out's omega_k scaled by
    e^{-beta dt}): it has a row per segment and the contact set has not changed since (every pair
    active at the previous push-out, ``warm``, is a candidate at P(t_k-): ``key`` of the
    candidates, sorted)."""
    if len(start) != len(ell) or len(warm) == 0:
        return False
    return np.count_nonzero(members(warm, key)) == len(warm)


@kernel(inline=True)
def rounds(k0, k_ext0, ell, decay, age, weights, shapes, controls, warm, last, factor):
    """The SQP of the push-out from P(t_k-) (tangents k0, extension k_ext0): constraints, solve,
    limit, iterate, until the KKT conditions hold to tol.

    ``decay`` = e^{-beta (t - sigma)} and ``age`` = t - sigma at the segment middles, ``weights``
    = (beta, c1, c2) of the energy (E3)/(E33)/(E35); ``shapes`` = (offsets, kinds, params,
    evaluations) of the obstacles; ``controls`` = (tol, margin, max_iter, breakdown_rate);
    ``warm`` the sorted keys of the pairs active before, which seed the working set; ``last`` the
    last push-out's omega_k, (n', r) or empty, and ``factor`` = e^{-beta dt} since it: the first
    iterate is their product (:func:`first_iterate`), from which the rounds start when
    :func:`warm_start` allows (scaled into the trust region as a round's step from omega = 0 would be,
    by the largest turn its iterate took), from omega = 0 otherwise (the same problem and the same stop, a
    better first iterate).
    Returns :data:`Rounds`; the breakdown test of each round is that of the QP's target, the
    total omega, whichever the first iterate.
    """
    tol, margin, max_iter, rate = controls
    beta, c1, c2 = weights
    metric = metric_of(k0, ell, decay, c1, c2)
    n, r = len(ell), 1 if k0.shape[1] == 2 else 3
    omega = np.zeros((n, r))
    it = at_rest(k0, k_ext0, ell)
    node, obstacle, phi, normal, seen, least = first_constraints(it.P, margin, shapes)
    E_before = depth(phi)
    travel, root_d = 0.0, math.sqrt(k0.shape[1])  # the distance the nodes moved, at most, since P(t_k-)
    s_node, s_obstacle, s_normal, b = node, obstacle, normal, np.zeros(len(phi))
    mu, work, lin_k = np.zeros(len(phi)), np.zeros(0, dtype=np.int64), k0  # arrays are never written in place
    turn_target = row_norm = bad_depth = infeasibility = complementarity = moved = 0.0
    bad_node = 0
    status, iterations, warmed = SOLVED, 0, False
    if E_before > tol:
        status = NOT_REACHED
        start = first_iterate(last, factor, n)
        if warm_start(start, ell, pair_keys(node, obstacle), warm):
            rest = it
            omega, warmed, it = start, True, iterate(k0, k_ext0, ell, start, rest.P, rest.turns)
            if it.turn > TRUST_TURN:  # scaled into the trust region, as a round's step from omega = 0 would be
                omega = start * (TRUST_TURN / it.turn)
                it = iterate(k0, k_ext0, ell, omega, rest.P, rest.turns)
            travel += root_d * it.step
            # every pair within the margin of P(t_k-) stays a candidate however far the iterate moved
            node, obstacle, phi, normal = next_constraints(it.P, travel, seen, least, margin + travel, shapes)
        for iterations in range(1, max_iter + 1):
            lin_k = it.k
            C, D = rows(it, ell, omega)
            b, work, G, mu, target, feasible = solve(C, D, metric, ell, omega, node, obstacle, phi, normal, warm)
            s_node, s_obstacle, s_normal = node, obstacle, normal
            proposed, turn_target, turn = proposal(omega, target, ell)
            if not feasible or turn_target > rate * E_before:
                status = ROWS_VANISH if not feasible else TOO_LARGE
                deepest = np.argmin(phi[work])
                row_norm = np.sqrt(max(G[deepest, deepest], 0.0)) if G.size else 0.0
                bad_node, bad_depth = node[work[deepest]], -phi[work[deepest]]
                mu = np.zeros(len(phi))
                break
            if turn > TRUST_TURN:
                proposed = omega + limit(k0, k_ext0, ell, omega, target - omega, depth(phi), shapes, margin, tol,
                                         it.turns)
            omega = proposed
            it = iterate(k0, k_ext0, ell, omega, it.P, it.turns)
            travel += root_d * it.step
            node, obstacle, phi, normal = next_constraints(it.P, travel, seen, least, margin + travel, shapes)
            warm = active_keys(s_node, s_obstacle, mu)  # the next round starts from this round's active set
            infeasibility, complementarity, moved = kkt(phi, pair_keys(node, obstacle), warm, it.step)
            if max(max(infeasibility, complementarity), moved) <= tol:
                status = SOLVED
                break
        if status == NOT_REACHED:
            bad_node, bad_depth = node[np.argmin(phi)] if len(phi) else n, depth(phi)
    nearest, mass = per_node(n, node, phi, s_node, mu)
    program = Program(lin_k, s_node, s_normal, b, work, mu)
    diagnosis = Diagnosis(turn_target, row_norm, bad_node, bad_depth, infeasibility, complementarity, moved)
    return Rounds(status, iterations, warmed, E_before, depth(phi), energy(omega, metric, ell, age, beta), omega,
                  it.k, it.k_ext, nearest, mass, active_keys(s_node, s_obstacle, mu), it.P, it.middles, program,
                  diagnosis)


class PushOut:
    """The push-out operator of a simulation: ``push_out(stem)`` rotates ``stem`` in place.

    It keeps, from its last push-out, the active constraints (to warm-start the
    working set of the next), omega_k and its time (the next push-out's first
    iterate is e^{-beta dt} omega_k: the weights e^{beta (t - s)} of (E3) grow by
    e^{beta dt} over the step dt between them) and the arguments of its rounds, from
    which :meth:`again` makes them again with their last linearised program
    (``program``) and diagnosis.
    """

    def __init__(self, field: DistanceField, model: Model, options: SolverOptions):
        self.field, self.model = field, model
        self.tol = options.pushout_tol * options.ds ** 2
        self.margin = options.contact_margin * options.ds
        self.max_iter = options.pushout_max_iter
        self.breakdown_rate = options.breakdown_rate
        self.warm = np.zeros(0, dtype=np.int64)
        self.last: tuple[float, np.ndarray] | None = None  # (t, omega_k) of the last push-out that moved the stem
        self._call: tuple | None = None  # the arguments of the last push-out's rounds
        self._weights = float(model.beta), float(model.c1), float(model.c2)  # the arguments that stay all run
        self._shapes = field.kernel_shapes
        self._controls = float(self.tol), float(self.margin), int(self.max_iter), float(self.breakdown_rate)
        self._none = {2: np.zeros((0, 1)), 3: np.zeros((0, 3))}  # no last omega_k, in the plane and in space

    def arguments(self, stem: Stem) -> tuple:
        """The arguments of :func:`rounds` for a push-out of ``stem``: its tangents and extension, then
        :meth:`given`'s at its time and grid."""
        return (np.ascontiguousarray(stem.k, dtype=float), np.ascontiguousarray(stem.k_ext, dtype=float)) + \
            self.given(stem.dim, stem.t, np.ascontiguousarray(stem.lengths, dtype=float),
                       stem.decay(self._weights[0]), stem.age)

    def given(self, dim: int, t: float, lengths: np.ndarray, decay: np.ndarray, age: np.ndarray) -> tuple:
        """The arguments of :func:`rounds` after the tangents, for a push-out in dimension ``dim`` at time
        t on the grid (ell, e^{-beta age}, age): with the last omega_k and e^{-beta dt} since it, of which
        the kernel makes the first iterate (none: empty, a cold start)."""
        warm, last, last_t = self.start(dim)
        return self.tail(lengths, decay, age, warm, last, factor_since(self._weights[0], float(t), last_t, last))

    def start(self, dim: int) -> tuple:
        """What the next push-out starts from: the warm start (the keys of the pairs active at the last), the
        last omega_k (empty, (0, r), for none) and its time."""
        if self.last is None:
            return self.warm, self._none[dim], 0.0
        return self.warm, self.last[1], float(self.last[0])

    def tail(self, lengths: np.ndarray, decay: np.ndarray, age: np.ndarray, warm: np.ndarray, last: np.ndarray,
             factor: float) -> tuple:
        """The arguments of :func:`rounds` after the tangents: the grid (ell, e^{-beta age}, age), the energy's
        weights, the obstacles and the controls, the warm start, the last omega_k and e^{-beta dt} since it."""
        return lengths, decay, age, self._weights, self._shapes, self._controls, warm, last, factor

    @property
    def constants(self) -> tuple:
        """The arguments of :func:`rounds` that stay all run but the obstacles: the energy's weights (beta,
        c1, c2) and the controls (tol, margin, max_iter, breakdown_rate)."""
        return self._weights, self._controls

    def __call__(self, stem: Stem) -> PushOutStep:
        call = self.arguments(stem)
        done = rounds(*call)
        stem.k, stem.k_ext = done.k, done.k_ext
        omega = done.omega.reshape(stem.n) if stem.dim == 2 else done.omega
        out = PushOutStep(omega, done.mass, done.phi, done.rounds, done.E_before, done.E_after, done.energy)
        out.breakdown = self.keep(stem, call, done)
        return out

    def keep(self, stem: Stem, call: tuple, done) -> Breakdown | None:
        """Keep what the next push-out starts from after the push-out ``done`` (the fields of an
        :data:`Outcome`) of the arguments ``call``, which left ``stem``: the active pairs, omega_k and
        its time when it solved, and the arguments themselves (:meth:`again`).  Returns the breakdown
        when the rounds did not solve, else None."""
        self._call = call
        self.warm = done.active
        self.last = (stem.t, done.omega) if done.status == SOLVED and done.rounds else None
        return None if done.status == SOLVED else self._breakdown(stem, done)

    @property
    def call(self) -> tuple | None:
        """The arguments of the last push-out's rounds (None before the first): the tangents k0 and extension
        k_ext0 of P(t_k-), then :meth:`tail`'s."""
        return self._call

    def again(self) -> Rounds | None:
        """The last push-out's rounds made again from its arguments, with their last linearised program
        and diagnosis (None before the first push-out).  The rounds are deterministic and read their
        arguments only, so these are the program and diagnosis of that push-out; its distance
        evaluations are counted apart, not in the run's counter."""
        if self._call is None:
            return None
        k0, k_ext0, ell, decay, age, weights, (offsets, kinds, params, evaluations), *rest = self._call
        return rounds(k0, k_ext0, ell, decay, age, weights, (offsets, kinds, params, np.zeros_like(evaluations)), *rest)

    @property
    def program(self) -> Program | None:
        """The last linearised program of the last push-out (:meth:`again`)."""
        done = self.again()
        return None if done is None else done.program

    def _breakdown(self, stem: Stem, done) -> Breakdown:
        """The breakdown at the deepest constraint of the working set (or, when the KKT conditions
        were not reached, the deepest candidate), at the current iterate."""
        nodes, why = stem.nodes(), done.diagnosis
        j = int(why.node)
        s = float(stem.start[j - 1] + stem.h[j - 1])
        if done.status == NOT_REACHED:
            text = (f"infeasibility {why.infeasibility:.3g}, complementarity {why.complementarity:.3g}, "
                    f"step {why.step:.3g}")
            return Breakdown(f"push-out did not reach the KKT conditions to {self.tol:.3g} in {done.rounds} rounds "
                             f"({text})", j, s, nodes[j].copy(), float("nan"), float(why.depth))
        if done.status == ROWS_VANISH:
            message = "the constraint rows vanish or cancel: no rotation moves the penetrating nodes out (B)"
        else:
            message = (f"the push-out needs a rotation of {why.turn:.3g} rad to remove a depth E = {done.E_before:.3g}, "
                       f"{why.turn / done.E_before:.3g} rad per unit depth, beyond breakdown_rate = "
                       f"{self.breakdown_rate:.3g}: no small push-out (B)")
        depth_j = float(why.depth)
        return Breakdown(f"{message}; deepest node s = {s:.4g} at depth {depth_j:.3g}, row norm {why.row_norm:.3g}",
                         j, s, nodes[j].copy(), float(why.row_norm), depth_j)
