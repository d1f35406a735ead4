"""Time-stepping schemes for the regular operator (41).

A scheme advances the stem from t_{k-1} to t_k without the obstacles: it
integrates k_t(s) = (int_0^{s ^ t} Psi d sigma) x k(s) (41), (E6) over one step
and grows the tip (Pex); the push-out (pig) then follows in the solver, with the
exact rotation whatever the scheme.

- ``euler``: the paper's own scheme (Section 7): forward Euler of (2d)/(E2) for
  the tangent, k <- k + dt I x k, I by trapezoid sums, as the paper's Matlab code
  does it; the push-out is the exact rotation (pig), as for every scheme.  |k|^2
  grows by (dt |I|)^2 per step (Simulation 2, gamma = 7: max | |k| - 1 | = 0.36,
  0.28, 0.12 at ds = 0.02, 0.01, 0.005, and the stem is as much too long); order 1.
- ``rotation``: Lie splitting with exact rotations (exponential Euler),
  k <- R[dt I(t_{k-1}, s)] k, I by the midpoint rule at each segment's middle
  (second order in ds).  |k| = 1 and every segment length are kept exactly;
  order 1 in dt.
- ``midpoint``: the exponential midpoint rule, a second-order Lie-group
  (Runge-Kutta-Munthe-Kaas) step: a ``rotation`` half step and growth to
  t_{k-1/2} give the half-step state, whose I rotates the tangents of t_{k-1} by
  the full step.  Exact rotations, order 2 in dt, two evaluations of Psi.
- ``strang``: Strang splitting R(dt/2) o P o R(dt/2) around the push-out P, R the
  ``midpoint`` flow.  The push-out at t_k acts on the grown part [0, t_k] and
  must be the last operator before a state is reported, so the records are the
  states right after P: the half step R(dt/2) that closes step k and the one that
  opens step k+1 are applied back to back, as two ``midpoint`` half steps with
  growth to t_{k-1/2} and t_k in between.  The push-out is a projection (it has no
  time step of its own and P o P = P), so around it Strang is Lie splitting with
  a finer regular flow: its order against the push-out is that of Lie.

Compiled: a scheme's whole step is one kernel, :func:`regular_advance`, whose ``kind``
picks the scheme; each evaluation of Psi inside it makes clinging's distance query at
the state's segment middles (from the bounds the last query left) and then one
compiled pass, :func:`rotation_step` (Psi, the midpoint rule and the rotations) or
:func:`euler_turn` (Psi, the trapezoids and k + dt I x k); growth is
:func:`~stemsolver.problem.stem.grown`.  The grids of the states Psi is frozen at
(their lengths ell and weights e^{-beta age}) depend on their times only, so Python
makes them beforehand with numpy's exp (``Scheme.grids``).  ``Scheme.advance`` is the
step alone; a simulation calls the same kernel inside its compiled block of steps
(:func:`stemsolver.run.solver.block`).  The kernel times the queries and the Psi steps
with the kernels' clock (:mod:`stemsolver.compiled.clock`), which the growth field
counts (``GrowthField.count``).
"""
from __future__ import annotations

import numpy as np

from .forces import psi_weighted
from ..compiled.clock import monotonic
from ..geometry.vectors import columns, midpoint_sums, segment_middles, turn
from ..compiled.jit import kernel
from ..problem.model import SCHEMES
from ..problem.stem import births, decay_of, grid_at, grown
from ..shapes.field import middles_nearest

EULER, LIE, MIDPOINT, STRANG = range(4)  # the kinds of regular_advance
GRID_SLOTS = 4  # the states Psi is frozen at in one step, at most (STRANG's)


@kernel
def rotation_step(k, k_ext, dt, k_psi, lengths, decay, kappa, phi, normal, gamma, delta0):
    """The exponential Euler step of (41): k <- R[dt I] k on the segments and k_ext <- R[dt I_tip]
    k_ext, I(s) = int_0^s Psi by the midpoint rule at each segment's middle, Psi = ``psi_weighted``
    of the state (k_psi, lengths, decay, phi, normal), which may have more segments than k (its
    first len(k) rows of I are used).  The plane's rotation or space's, by the dimension of k when it
    runs: one compiled kernel serves both, and so does a simulation's step.  Returns k, k_ext and the
    number of points where grad psi was evaluated."""
    weighted, evaluated = psi_weighted(k_psi, lengths, decay, kappa, phi, normal, gamma, delta0)
    inner, total = midpoint_sums(weighted, np.ones(len(weighted)))
    if k.shape[1] == 2:
        k, k_ext = turn(k, k_ext, inner[:, 0], total[0], dt)
    else:
        k, k_ext = turn(k, k_ext, inner, total, dt)
    return k, k_ext, evaluated


@kernel(inline=True)
def clinging_query(k, lengths, at, psi, query, shapes):
    """Clinging's distance query at the segment middles of the state (k, lengths), when ``psi`` = (kappa,
    gamma, delta0, clinging) asks for it (:func:`~stemsolver.shapes.field.middles_nearest`, from the bounds
    ``query`` = (middles, least) the last one left; ``shapes`` = (offsets, kinds, params, evaluations)):
    at the middles ``at`` where the caller has them (the state's record made them), else at those made
    here (``at`` empty).  Returns Phi and n at the middles (empty without clinging: no normal is read then),
    the new bounds and the clock's reading after it."""
    middles, least = query
    offsets, kinds, params, evaluations = shapes
    if psi[3]:
        M = at if len(at) else segment_middles(k, lengths)
        phi, normal, middles, least = middles_nearest(M, middles, least, psi[2], offsets, kinds, params,
                                                      evaluations)
    else:
        phi, normal = np.zeros(0), np.zeros((0, k.shape[1]))
    return phi, normal, (middles, least), monotonic()


@kernel(inline=True)
def counted(counts, evaluated, start, queried):
    """``counts`` = (points where grad psi was evaluated, seconds of the queries, seconds of the Psi steps)
    with one more evaluation of Psi: its points, and the clock's readings at its start, after its query and
    now (after its step)."""
    return counts[0] + evaluated, counts[1] + (queried - start), counts[2] + (monotonic() - queried)


@kernel(inline=True)
def psi_turn(k, k_ext, dt, k_psi, lengths, decay, psi, query, shapes, counts, at):
    """:func:`rotation_step` with Psi at the state (k_psi, lengths, decay), after clinging's query there
    (:func:`clinging_query`, at the state's middles ``at`` or, empty, at those it makes); ``psi`` = (kappa,
    gamma, delta0, clinging).  Returns k, k_ext, the query's new bounds and ``counts`` with this evaluation
    of Psi (:func:`counted`)."""
    start = monotonic()
    phi, normal, query, queried = clinging_query(k_psi, lengths, at, psi, query, shapes)
    k, k_ext, evaluated = rotation_step(k, k_ext, dt, k_psi, lengths, decay, psi[0], phi, normal, psi[1], psi[2])
    return k, k_ext, query, counted(counts, evaluated, start, queried)


@kernel(inline=True)
def trapezoid_sums(weighted, h, sigma, t):
    """I(t, s) of ``euler`` from Psi_l h_l (n, r): at each segment middle sigma_l the trapezoids between
    the middles plus the rectangle psi_0 sigma_0 of [0, sigma_0], and over [0, t] the last plus the
    rectangle psi_n (t - sigma_n); term by term the sums of scipy's ``cumulative_trapezoid``
    (d (y_{l+1} + y_l) / 2 summed in order), as the paper's Matlab code takes them."""
    n, r = weighted.shape
    inner, total = np.empty((n, r)), np.empty(r)
    for q in range(r):
        previous = weighted[0, q] / h[0]
        start, running = previous * sigma[0], 0.0
        inner[0, q] = running + start
        for i in range(1, n):
            psi = weighted[i, q] / h[i]
            running += (sigma[i] - sigma[i - 1]) * (psi + previous) / 2.0
            inner[i, q] = running + start
            previous = psi
        total[q] = inner[n - 1, q] + previous * (t - sigma[n - 1])
    return inner, total


@kernel(inline=True)
def first_order(k, w):
    """k + w x k: the rotation vectors w (n, r) applied to the tangents k (n, d) to first order (the
    products and differences of numpy's cross product, term by term)."""
    n, d = k.shape
    out = np.empty((n, d))
    for l in range(n):
        if d == 2:
            out[l, 0], out[l, 1] = k[l, 0] + w[l, 0] * -k[l, 1], k[l, 1] + w[l, 0] * k[l, 0]
        else:
            out[l, 0] = k[l, 0] + (w[l, 1] * k[l, 2] - w[l, 2] * k[l, 1])
            out[l, 1] = k[l, 1] + (w[l, 2] * k[l, 0] - w[l, 0] * k[l, 2])
            out[l, 2] = k[l, 2] + (w[l, 0] * k[l, 1] - w[l, 1] * k[l, 0])
    return out


@kernel(inline=True)
def euler_turn(k, k_ext, dt, h, t, ds, lengths, decay, psi, query, shapes, counts, at):
    """The forward Euler step of (2d)/(E2), k <- k + dt I x k and k_ext <- k_ext + dt I_tip x k_ext, I
    by :func:`trapezoid_sums` of Psi at the state (k, h at t), after clinging's query (:func:`psi_turn`'s
    arguments and returns)."""
    start = monotonic()
    phi, normal, query, queried = clinging_query(k, lengths, at, psi, query, shapes)
    weighted, evaluated = psi_weighted(k, lengths, decay, psi[0], phi, normal, psi[1], psi[2])
    inner, total = trapezoid_sums(weighted, h, births(h, ds), t)
    n, d = k.shape
    w, tip = np.empty((n, inner.shape[1])), np.empty((1, inner.shape[1]))
    for q in range(inner.shape[1]):
        for l in range(n):
            w[l, q] = dt * inner[l, q]
        tip[0, q] = dt * total[q]
    out, out_ext = first_order(k, w), first_order(k_ext.reshape(1, d), tip)[0]
    return out, out_ext, query, counted(counts, evaluated, start, queried)


@kernel(inline=True)
def regular_advance(k, k_ext, h, t0, t, ds, kind, grids, psi, query, shapes, at):
    """The regular step (41) with growth (Pex) from t0 to t, of each scheme, in one compiled call:
    ``kind`` EULER, LIE (``rotation``), MIDPOINT or STRANG (two MIDPOINT steps, to (t0 + t) / 2 and to t).

    - EULER: k <- k + (t - t0) I x k with Psi at the state of t0 (:func:`euler_turn`), then growth to t;
    - LIE: k <- R[(t - t0) I] k with Psi at the state of t0 (:func:`psi_turn`), then growth to t;
    - MIDPOINT: a LIE step to the half time t_h = (t0 + t) / 2 gives the half-step state, whose Psi
      rotates the tangents of t0 by the full step, then growth to t.

    ``h``: the parameter lengths at t0; ``grids``: the (lengths, e^{-beta age}) of the states Psi is
    frozen at, in the order the steps reach them (t0; t0 and t_h; t0, its half time, (t0 + t) / 2 and
    its half time), the unused slots any grid; ``psi`` = (kappa, gamma, delta0, clinging, active), no turn
    at all when not ``active`` (neither gravity nor clinging); ``at``: the segment middles of the state of t0
    where the caller has them (clinging's first query reads them), else empty (the query makes them).
    Returns k and k_ext at t (on the grid of t, :func:`~stemsolver.problem.stem.grid_at`), the clinging
    query's bounds, and the counts of :func:`counted`: the number of points where grad psi was evaluated and
    the seconds of the queries and of the Psi steps."""
    kappa, gamma, delta0, clinging, active = psi
    forces = (kappa, gamma, delta0, clinging)
    counts = (0, 0.0, 0.0)
    none = at[:0]  # no middles: a later state's query makes its own
    ends = (t, t) if kind != STRANG else ((t0 + t) / 2, t)
    start = t0
    for part in range(1 if kind != STRANG else 2):
        end = ends[part]
        if active:
            lengths, decay = grids[2 * part]
            first = at if part == 0 else none  # the state of t0 is the first part's
            if kind == EULER:
                k, k_ext, query, counts = euler_turn(k, k_ext, end - start, h, start, ds, lengths, decay, forces,
                                                     query, shapes, counts, first)
            elif kind == LIE:
                k, k_ext, query, counts = psi_turn(k, k_ext, end - start, k, lengths, decay, forces, query, shapes,
                                                   counts, first)
            else:
                half_time = (start + end) / 2
                k_half, k_ext_half, query, counts = psi_turn(k, k_ext, half_time - start, k, lengths, decay, forces,
                                                             query, shapes, counts, first)
                k_half, h_half = grown(k_half, k_ext_half, half_time, ds)
                lengths, decay = grids[2 * part + 1]
                k, k_ext, query, counts = psi_turn(k, k_ext, end - start, k_half, lengths, decay, forces, query,
                                                   shapes, counts, none)
        k, h = grown(k, k_ext, end, ds)
        start = end
    return k, k_ext, query, counts


class Scheme:
    """A regular step (41) with growth (Pex): one call of :func:`regular_advance`, ``kind`` picking the
    scheme and ``frozen(t0, t)`` the times of the states Psi is frozen at after t0's own.

    Attributes
    ----------
    name : str
        The value of ``SolverOptions.scheme`` that selects it.
    order : int
        Design order in dt of the regular step.
    """

    name = "scheme"
    order = 1
    kind = LIE

    def frozen(self, t0: float, t: float) -> tuple[float, ...]:
        return ()

    def grids(self, stem, growth, t: float) -> tuple:
        """The grids (ell, e^{-beta age}) of the states Psi is frozen at in a step of ``stem`` to t
        (:func:`regular_advance`'s ``grids``)."""
        times = self.frozen(stem.t, t) if growth.active else ()
        first = stem.lengths, stem.decay(growth.beta)
        grids = (first,) + tuple((g.lengths, decay_of(g.age, growth.beta))
                                 for g in (grid_at(time, stem.ds, stem.alpha) for time in times))
        return grids + (first,) * (GRID_SLOTS - len(grids))

    def arguments(self, stem, growth, t: float) -> tuple:
        """The arguments of :func:`regular_advance` for a step of ``stem`` to t."""
        bounds = growth.middle_bounds
        return (stem.k, stem.k_ext, stem.h, float(stem.t), float(t), float(stem.ds), self.kind,
                self.grids(stem, growth, t), growth.forces(), (bounds.middles, bounds.least),
                growth.field.kernel_shapes, np.empty((0, stem.dim)))

    def advance(self, stem, growth, t: float) -> None:
        """One regular step from stem.t to t with Psi frozen at stem.t (and, for the second-order
        schemes, at the states inside the step), then growth to t."""
        k, k_ext, query, counts = regular_advance(*self.arguments(stem, growth, t))
        stem.step_to(k, k_ext, grid_at(t, stem.ds, stem.alpha))
        growth.middle_bounds.middles, growth.middle_bounds.least = query
        growth.count(*counts)


class ForwardEuler(Scheme):
    name = "euler"
    kind = EULER

    def cumulative(self, weighted: np.ndarray, stem) -> tuple[np.ndarray, np.ndarray]:
        """(I at each segment, I over the whole grown part) from Psi_l h_l, (n,) or (n, 3), by
        :func:`trapezoid_sums`."""
        inner, total = trapezoid_sums(np.ascontiguousarray(columns(weighted)), stem.h, stem.sigma, float(stem.t))
        return (inner[:, 0], total[0]) if weighted.ndim == 1 else (inner, total)

    def apply(self, k: np.ndarray, w: np.ndarray) -> np.ndarray:
        """k + w x k: the rotation vectors w, (n,) or (n, 3), applied to the tangents k to first order
        (:func:`first_order`, the update of a step)."""
        return first_order(np.ascontiguousarray(k, dtype=float), columns(w))


class LieRotation(Scheme):
    name = "rotation"
    kind = LIE


class ExponentialMidpoint(Scheme):
    """k(t) = R[dt I(t_{k-1/2}, s; half-step state)] k(t_{k-1}), then growth to t."""

    name = "midpoint"
    order = 2
    kind = MIDPOINT

    def frozen(self, t0, t):
        return (t0 + t) / 2,


class Strang(ExponentialMidpoint):
    """The closing half step R(dt/2) of the previous step and the opening one of this: two
    ``midpoint`` steps, to m = (t0 + t) / 2 and to t."""

    name = "strang"
    kind = STRANG

    def frozen(self, t0, t):
        middle = (t0 + t) / 2
        return (t0 + middle) / 2, middle, (middle + t) / 2


SCHEME_CLASSES = {cls.name: cls for cls in (LieRotation, ForwardEuler, ExponentialMidpoint, Strang)}
if tuple(SCHEME_CLASSES) != SCHEMES:  # the options validate a scheme by its name in SCHEMES
    raise ImportError(f"the schemes {tuple(SCHEME_CLASSES)} differ from stemsolver.problem.model.SCHEMES {SCHEMES}")


def make_scheme(name: str) -> Scheme:
    return SCHEME_CLASSES[name]()
