"""``python -m stemsolver.compiled.warm``: compile every kernel into the on-disk cache.

Runs a few steps of tiny scenes that together call every kernel with the
signatures a run uses: each scheme, the plane and space, every obstacle shape
(a union included), clinging and gravity.  ``make install`` runs it, so a later
run loads the kernels from the cache instead of compiling them.
"""
from __future__ import annotations

import time

from .. import (Box, Capsule, Clinging, Disc, HalfPlane, Model, Scene, SolverOptions, StraightStem, Union,
               simulate)
from ..problem.model import SCHEMES


def scenes() -> list[Scene]:
    """A planar and a spatial scene with every shape near a short vertical stem."""
    out = []
    for dim in (2, 3):
        def lift(p):
            return p if dim == 2 else (p[0], 0.0, p[1])
        shapes = (Disc(lift((0.08, 0.3)), 0.1), HalfPlane(lift((0.0, 0.8)), lift((0.0, -1.0))),
                  Union((Box(lift((-0.15, 0.35)), (0.05,) * dim),
                         Capsule(lift((-0.3, 0.5)), lift((-0.12, 0.6)), 0.05))))
        out.append(Scene(StraightStem(0.1, lift((0.0, 1.0))), shapes))
    return out


def main() -> None:
    clock = time.perf_counter()
    model = Model(beta=2, kappa=1, clinging=Clinging(7, 0.05))
    for scene in scenes():
        for scheme in SCHEMES:
            simulate(scene, model, SolverOptions(ds=0.02, T=0.3, scheme=scheme))
    print(f"stemsolver: kernels ready in the cache ({time.perf_counter() - clock:.1f} s)")


if __name__ == "__main__":
    main()
