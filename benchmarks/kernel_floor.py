"""What a step of the solve would cost with no Python between its compiled calls: each call timed from compiled code.

    python benchmarks/kernel_floor.py [--ds 0.005] [--T 12] [--scheme rotation] [--every 8]

Simulation 2 (gamma 7) runs to T once, on one core, with every compiled kernel of
:mod:`stemsolver` wrapped so that the arguments of each outermost kernel call made for every
``--every``-th block of steps are kept (the block itself, :func:`stemsolver.run.solver.block`,
a compiled call of ``Simulation.steps_per_call`` steps, and the kernels Python calls to make
its schedule; a kernel called by another is inside its caller's time).  Each kept call is then
timed again from compiled code (a numba loop around it: no boxing of its arguments and results,
no Python between the calls, the caches warm from the repeats; least of 3 batches of 5 calls),
and its time a step is the sum over the kept calls of that kernel divided by the steps those
blocks made.  Their sum is a floor of the solve a step (``Simulation.steps()``, which
``benchmarks/targets.py`` times): what a step costs in compiled code alone, the rest of the solve
being the Python between the calls (the numpy of the schedule, the records) and the boxing.
Prints one row a kernel and the sum, with the solve a step measured in the same process
(the least of 3 solves).
"""
from __future__ import annotations

import argparse
import functools
import importlib
import pkgutil
import time
from collections import defaultdict

import numba
from numba.core.registry import CPUDispatcher

import stemsolver
from pipeline.studies.cpu import pin_one_core
from stemsolver import Simulation, SolverOptions
from stemsolver.problem import paper


def kept_calls(sim: Simulation, every: int) -> tuple[dict[str, list], int]:
    """Run ``sim`` to its end with its kernels wrapped: {kernel name: [(kernel, arguments)]} of the outermost
    calls made for every ``every``-th block of steps (the block and the kernels called before it), and the
    number of steps those blocks made."""
    calls, depth, blocks, sampled = defaultdict(list), [0], [0], [0]

    def wrapped(kernel):
        def call(*args):
            depth[0] += 1
            try:
                result = kernel(*args)
            finally:
                depth[0] -= 1
            if depth[0] == 0:
                kept = blocks[0] % every == 0
                if kept:
                    calls[kernel.__name__].append((kernel, args))
                if kernel.__name__ == "block":
                    sampled[0] += result.made if kept else 0
                    blocks[0] += 1
            return result
        return call

    made = {}
    for info in pkgutil.walk_packages(stemsolver.__path__, "stemsolver."):
        module = importlib.import_module(info.name)
        for name, value in list(vars(module).items()):
            if isinstance(value, CPUDispatcher):
                setattr(module, name, made.setdefault(id(value), wrapped(value)))
    for _ in sim.steps():
        pass
    return dict(calls), sampled[0]


@functools.cache
def compiled_loop(kernel):
    """A compiled loop of ``repeats`` calls of ``kernel(*arguments)`` (one a kernel, compiled once a signature)."""
    @numba.njit
    def loop(arguments, repeats):
        for _ in range(repeats):
            kernel(*arguments)
    return loop


def from_compiled(kernel, args) -> float:
    """Seconds of one call of ``kernel(*args)`` from a compiled loop: least of 3 batches of 5."""
    loop = compiled_loop(kernel)
    loop(args, 1)
    best = float("inf")
    for _ in range(3):
        clock = time.perf_counter()
        loop(args, 5)
        best = min(best, (time.perf_counter() - clock) / 5)
    return best


def solve_per_step(sim: Simulation) -> float:
    """CPU seconds a step of the whole solve of ``sim`` (``Simulation.steps()``), its kernels loaded first."""
    sim.prepare()
    clock = time.process_time()
    for _ in sim.steps():
        pass
    return (time.process_time() - clock) / sim.steps_made


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ds", type=float, default=0.005)
    parser.add_argument("--T", type=float, default=12.0)
    parser.add_argument("--scheme", default="rotation")
    parser.add_argument("--every", type=int, default=8)
    args = parser.parse_args()
    pin_one_core()
    scene = paper.simulation2(7.0)
    options = SolverOptions(ds=args.ds, T=args.T, scheme=args.scheme)
    per_step = min(solve_per_step(Simulation(*scene, options)) for _ in range(3))
    sim = Simulation(*scene, options)
    sim.prepare()
    calls, sampled = kept_calls(sim, args.every)
    print(f"Simulation 2, gamma 7, T {args.T:g}, ds {args.ds:g}, {args.scheme}: {sim.steps_made} steps in blocks of "
          f"{sim.steps_per_call}, every {args.every}th block kept ({sampled} steps)\n")
    print("| kernel | us a step from compiled code | calls a step |")
    print("|---|---|---|")
    total = 0.0
    for name in sorted(calls):
        seconds = sum(from_compiled(kernel, arguments) for kernel, arguments in calls[name]) / sampled
        total += seconds
        print(f"| {name} | {seconds * 1e6:.2f} | {len(calls[name]) / sampled:.2f} |")
    print(f"| all kernels | {total * 1e6:.1f} | |")
    print(f"| the solve a step (`Simulation.steps()`, CPU) | {per_step * 1e6:.1f} | |")


if __name__ == "__main__":
    main()
