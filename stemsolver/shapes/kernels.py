"""The distance kernels of every shape: Phi and n (sdist) at points, and the bound of the broad phase.

The obstacles are arrays of primitive parameters (:class:`ShapeArrays`: obstacle
o is the union of its rows, a union of shapes the list of their rows).
``evaluate`` is Phi and n of every obstacle at the points asked for,
``lower_bounds`` bounds Phi from below over boxes of points, which is what the
broad phase of :mod:`stemsolver.shapes.field` needs to skip far obstacles
without evaluating a distance, and ``signed_distance`` is Phi, n and the
nearest obstacle at every point.

The compiled dispatch over the primitive kinds is generated from the registry
:data:`stemsolver.shapes.base.KINDS`: :func:`dispatch` chains one inline kernel per
kind (``if kind == code: its formula, else the rest of the chain``), which numba
inlines into the loops as the if-elif over the kinds; the loops are kernels
(``cache=True``) and load from the on-disk cache like every other.  Their cache entries
are keyed on the sources of the modules they call (:func:`stemsolver.compiled.jit.called_sources`
follows the chain to every shape module of the registry), so a new or edited shape module
recompiles them.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..compiled.jit import kernel
from .base import KINDS, WIDTH

BLOCK = 32  # consecutive points per block of the broad phase (module field), passed to every ``evaluate``


def dispatch(formulas):
    """One inline kernel ``(kind, d, at, row, params, p)`` that applies ``formulas[kind]`` to the rest of
    its arguments (the last formula to every kind past the others).  Its source is written out as one flat
    ``if`` chain (the number of kinds is known only here), in place of a chain of nested inline kernels, one
    per kind, that every kernel inlining it compiled link by link (the compile-time work of issue 21)."""
    names = {"__name__": __name__} | {f"formula{code}": formula for code, formula in enumerate(formulas)}
    branches = "".join(f"    if kind == {code}:\n        return formula{code}(d, at, row, params, p)\n"
                       for code in range(len(formulas) - 1))
    source = (f"def chain(kind, d, at, row, params, p):\n{branches}"
              f"    return formula{len(formulas) - 1}(d, at, row, params, p)\n")
    exec(compile(source, __file__, "exec"), names)
    return kernel(inline=True)(names["chain"])


distance = dispatch([formulas[0] for formulas in KINDS])
bound = dispatch([formulas[1] for formulas in KINDS])


@kernel
def lower_bounds(lo, hi, offsets, kinds, params):
    """bound[b, o]: a lower bound of max(Phi_o, 0) over the box [lo_b, hi_b] (rows b of lo and hi), the
    least over the obstacle's primitives (the broad phase)."""
    (nb, d), n_obs = lo.shape, len(offsets) - 1
    out = np.full((nb, n_obs), np.inf)
    for b in range(nb):
        box = (lo[b, 0], lo[b, 1], lo[b, 2] if d == 3 else 0.0, hi[b, 0], hi[b, 1], hi[b, 2] if d == 3 else 0.0)
        for o in range(n_obs):
            for p in range(offsets[o], offsets[o + 1]):
                row = (params[p, 0], params[p, 1], params[p, 2], params[p, 3], params[p, 4], params[p, 5], params[p, 6])
                out[b, o] = min(out[b, o], bound(kinds[p], d, box, row, params, p))
    return out


@kernel
def evaluate(x, wanted, block, offsets, kinds, params, evaluations, merged):
    """Phi_o and n_o (sdist) of every obstacle o at every point x_j with wanted[j // block, o]
    (inf and 0 elsewhere), counted in evaluations[o]: (m, n_obs) and (m, n_obs, d), or with
    ``merged`` those of the nearest obstacle, (m, 1) and (m, 1, d), what :func:`nearest` makes of
    the first.  Obstacle o is the union of its primitives, Phi = min (exact outside), ties to the
    first primitive and, merged, to the first obstacle.  The kinds' formulas take and return
    numbers (see :mod:`stemsolver.shapes.base`), so the compiled loop has no call per point and
    holds a point's coordinates in registers."""
    m, d = x.shape
    n_obs = len(offsets) - 1
    phi = np.full((m, 1 if merged else n_obs), np.inf)
    normal = np.zeros((m, 1 if merged else n_obs, d))
    for o in range(n_obs):
        col = 0 if merged else o
        count = 0
        for b in range(wanted.shape[0]):
            if not wanted[b, o]:
                continue
            for j in range(b * block, min((b + 1) * block, m)):
                count += 1
                at = (x[j, 0], x[j, 1], x[j, 2] if d == 3 else 0.0)
                for p in range(offsets[o], offsets[o + 1]):
                    row = (params[p, 0], params[p, 1], params[p, 2], params[p, 3], params[p, 4], params[p, 5],
                           params[p, 6])
                    value, v0, v1, v2 = distance(kinds[p], d, at, row, params, p)
                    if value < phi[j, col]:
                        phi[j, col] = value
                        normal[j, col, 0], normal[j, col, 1] = v0, v1
                        if d == 3:
                            normal[j, col, 2] = v2
        evaluations[o] += count
    return phi, normal


@kernel
def nearest(phi, normal):
    """Phi, n and the index of the nearest obstacle per point (-1 where none was evaluated)."""
    m, n_obs, d = normal.shape
    best = np.full(m, np.inf)
    n = np.zeros((m, d))
    which = np.full(m, -1)
    for j in range(m):
        for o in range(n_obs):
            if phi[j, o] < best[j]:
                best[j], which[j] = phi[j, o], o
                for q in range(d):
                    n[j, q] = normal[j, o, q]
    return best, n, which


@kernel
def signed_distance(x, offsets, kinds, params):
    """Phi, n and the index of the nearest obstacle at each row of x (no broad phase)."""
    every = np.ones((-(-len(x) // BLOCK), len(offsets) - 1), dtype=np.bool_)
    counts = np.zeros(len(offsets) - 1, dtype=np.int64)
    phi, normal = evaluate(x, every, np.int64(BLOCK), offsets, kinds, params, counts, np.False_)
    return nearest(phi, normal)


@dataclass(frozen=True)
class ShapeArrays:
    """Obstacles as arrays for the kernels: obstacle o is the union of the primitives
    offsets[o]..offsets[o+1]-1, each a kind and a row of parameters."""

    offsets: np.ndarray
    kinds: np.ndarray
    params: np.ndarray

    @classmethod
    def of(cls, obstacles) -> "ShapeArrays":
        rows = [obstacle.primitives() for obstacle in obstacles]
        offsets = np.concatenate(([0], np.cumsum([len(r) for r in rows]))).astype(np.int64)
        flat = [p for r in rows for p in r]
        kinds = np.array([k for k, _ in flat], dtype=np.int64)
        params = np.array([prm for _, prm in flat], dtype=float).reshape(len(flat), WIDTH)
        return cls(offsets, kinds, params)

    def sdist(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return signed_distance(np.ascontiguousarray(x, dtype=float), self.offsets, self.kinds, self.params)

