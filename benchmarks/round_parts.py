"""Where a step's time goes: each kernel of a push-out round, of the regular step and of the record timed on its own.

    python benchmarks/round_parts.py [--step 1500] [--scheme rotation]

Simulation 2 (gamma 7, T 12, ds 0.005) runs ``--step`` steps; the push-out of the
last one is made again from the arguments its operator keeps (``PushOut.call``: the
tangents of P(t_k-) it starts from, the grid, the warm start).  Each part is then called
from Python on that state:

- the push-out's kernels (:mod:`stemsolver.pushout.sqp`, :mod:`stemsolver.pushout.dual`) at the
  push-out's result omega_k: ``iterate`` (the rotation (pig) and the boxes, from the
  turns of the same iterate), ``rows`` (the linearisation: in the plane views of the iterate's nodes and
  middles, so its figure is the call from Python alone), ``constraints`` (the distances
  below the nodes' lower bounds, :func:`~stemsolver.pushout.sqp.next_constraints`), ``constraint sums`` (the
  QP's right side and the factors of the Gram matrix of all the candidates, one pass), the working set's
  ``gram block``,
  ``least_distance`` and ``rotation`` (410) on the last working set, ``proposal``;
  a round calls each once when its working set is found at the first try;
- the whole ``rounds`` call, per round;
- the regular step: clinging's distance query at the segment middles (a run's, from the bounds
  its last query left, as the next step makes it; and a first query, the broad phase alone) and
  the compiled step (:func:`~stemsolver.regular.schemes.rotation_step`: Psi and the rotation);
- the record's pass (:func:`~stemsolver.run.solver.figures`), making the nodes and middles and given
  those of the push-out's last iterate.

Each is the least over 15 interleaved batches of the median of 60 calls, on one
core (the machine is shared).  A call from Python adds its dispatch, about a
microsecond, which inside ``rounds`` is a direct call; the parts of a round summed
against ``rounds`` per round show what is left between them (allocation, the
working-set logic, the KKT test).
"""
from __future__ import annotations

import argparse
import copy
import time

import numpy as np

from pipeline.studies.cpu import pin_one_core
from stemsolver import Simulation, SolverOptions
from stemsolver.problem import paper
from stemsolver.pushout.dual import constraint_sums, gram_block, least_distance, metric_of, rotation
from stemsolver.pushout.sqp import first_constraints, iterate, next_constraints, no_turns, proposal, rounds, rows
from stemsolver.regular.schemes import rotation_step
from stemsolver.run.solver import figures


def timed(parts: dict, outer: int = 15, inner: int = 60) -> dict[str, float]:
    """Microseconds per call of each (function, arguments): least over ``outer`` interleaved batches
    of the median of ``inner`` calls."""
    best = dict.fromkeys(parts, np.inf)
    for f, args in parts.values():
        f(*args)
    for _ in range(outer):
        for name, (f, args) in parts.items():
            times = []
            for _ in range(inner):
                clock = time.perf_counter()
                f(*args)
                times.append(time.perf_counter() - clock)
            best[name] = min(best[name], float(np.median(times)) * 1e6)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--step", type=int, default=1500)
    parser.add_argument("--scheme", default="rotation", choices=("rotation", "midpoint"))
    args = parser.parse_args()
    pin_one_core()
    sim = Simulation(*paper.simulation2(7.0), SolverOptions(ds=0.005, T=12.0, scheme=args.scheme))
    for _ in range(args.step):
        record = sim.step()
    call, program = sim.push_out.call, sim.push_out.program
    k0, k_ext0, ell, decay, age, (beta, c1, c2), shapes, (tol, margin, *_), warm, _, _ = call
    n = len(ell)
    omega = record.omega.reshape(n, -1)
    nodes = record.P
    cold = iterate(k0, k_ext0, ell, np.zeros_like(omega), nodes, no_turns(n))
    *_, seen, least = first_constraints(cold.P, margin, shapes)
    ref = iterate(k0, k_ext0, ell, omega, nodes, no_turns(n)).turns
    it = iterate(k0, k_ext0, ell, omega, nodes, ref)
    C, D = rows(it, ell, omega)
    node, obstacle, phi, normal = next_constraints(nodes, 0.0, seen.copy(), least.copy(), margin + np.sqrt(2) * it.step, shapes)
    metric = metric_of(k0, ell, decay, c1, c2)
    work = program.work
    moved, y, z = constraint_sums(C, D, metric, ell, omega, node, normal)
    G = gram_block(y, z, work, work)
    b = moved - phi
    mu, _ = least_distance(G, b[work])
    round_parts = {
        "iterate": (iterate, (k0, k_ext0, ell, omega, nodes, ref)),
        "rows": (rows, (it, ell, omega)),
        "constraints": (next_constraints, (nodes, 0.0, seen, least, margin + np.sqrt(2) * it.step, shapes)),
        "constraint sums": (constraint_sums, (C, D, metric, ell, omega, node, normal)),
        "gram block": (gram_block, (y, z, work, work)),
        "least_distance": (least_distance, (G, b[work])),
        "rotation (410)": (rotation, (C, D, metric, mu, node[work], normal[work])),
        "proposal": (proposal, (omega, omega, ell)),
    }
    per_round = dict.fromkeys(round_parts, 1)
    stem = sim.stem
    clinging, kappa = sim.model.clinging, float(sim.model.kappa) if "gravity" in sim.effects else 0.0
    delta0 = float(clinging.delta0)
    phi_mid, normal_mid = sim.field.at_middles(stem.k, stem.lengths, delta0)
    left = sim.growth.middle_bounds  # what the run's last clinging query left: a query as the next step makes it

    def clinging_query():
        return sim.field.at_middles(stem.k, stem.lengths, delta0, copy.copy(left))
    other_parts = {
        "rounds (whole push-out)": (rounds, call),
        "clinging query (middles), a run's": (clinging_query, ()),
        "clinging query (middles), a first": (sim.field.at_middles, (stem.k, stem.lengths, delta0)),
        "regular step kernel": (rotation_step, (stem.k, stem.k_ext, float(sim.dt), stem.k,
                                                stem.lengths, stem.decay(float(sim.model.beta)), kappa, phi_mid,
                                                normal_mid, float(clinging.gamma), delta0)),
        "record (figures)": (figures, (stem.k, stem.lengths, omega, np.ones(n), np.zeros(n + 1), float(tol), True,
                                       np.empty((0, 2)), np.empty((0, 2)))),
        "record (figures), given the iterate's nodes and middles": (
            figures, (stem.k, stem.lengths, omega, np.ones(n), np.zeros(n + 1), float(tol), True, it.P, it.middles)),
    }
    seconds = timed(round_parts | other_parts)
    count = rounds(*call).rounds
    print(f"Simulation 2, {args.scheme}, step {args.step}: n = {n} segments, {len(node)} candidates, "
          f"{len(work)} in the working set, {count} rounds in this push-out\n")
    print("| part | us per call | ns per segment | calls per round | us per round |")
    print("|---|---|---|---|---|")
    total = 0.0
    for name in round_parts:
        us = seconds[name]
        total += us * per_round[name]
        print(f"| {name} | {us:.2f} | {us * 1e3 / n:.1f} | {per_round[name]} | {us * per_round[name]:.2f} |")
    whole = seconds["rounds (whole push-out)"]
    print(f"| sum of the parts | | {total * 1e3 / n:.1f} | | {total:.2f} |")
    print(f"| `rounds` per round ({whole:.1f} us / {count}) | | {whole / count * 1e3 / n:.1f} | | {whole / count:.2f} |")
    for name in list(other_parts)[1:]:
        print(f"| {name} | {seconds[name]:.2f} | {seconds[name] * 1e3 / n:.1f} | | |")


if __name__ == "__main__":
    main()
