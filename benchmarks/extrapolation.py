"""Richardson extrapolation of whole runs against the plain schemes, with contact.

    python benchmarks/extrapolation.py [--scenes simulation1 simulation2] [--repeats R]

With obstacles every scheme is first order in dt: the push-out (pig) is a
projection split off the regular step (41) (docs/accuracy.md).  If the error of
the final curve is C ds + o(ds) at dt = ds / m, two runs at ds and ds / 2
combine into

    P_x(s) = 2 P_{ds/2}(s) - P_ds(s),

both polygons taken at the same arc length s (the nodes of the finer run; the
coarser one interpolated along its arc length; :func:`pipeline.run.estimate.extrapolated`,
what ``solver.extrapolate`` writes), whose error is o(ds).  This
script measures it: every plain variant of the accuracy study but ``euler``, on
a ladder of ds, and each pair (ds, ds / 2) of one variant extrapolated, the cost
of a pair being the CPU time of its two runs.  Errors are the accuracy study's
(:mod:`pipeline.studies.accuracy`: max over arc length of |P - P_ref| at T, and
the tip) against its reference (``REFERENCE_SCHEME`` at ``REFERENCE_DS``, dt = ds / ``REFERENCE_M``: ``midpoint`` at ds = 0.000625,
dt = ds / 8) on
its scenes (``simulation1``: ``simulation1_left``; ``simulation2``:
``study/simulation2_t5``), CPU times medians of ``--repeats`` runs pinned to one
core.  It prints one table of every run and pair, and for each tolerance the
cheapest plain run and the cheapest pair that reach it.
"""
from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time

import numpy as np
import pandas as pd

from pipeline.run.estimate import extrapolated
from pipeline.studies.accuracy import (REFERENCE_DS, REFERENCE_M, REFERENCE_SCHEME, errors, load_scene, run,
                                       variant_label)
from pipeline.studies.cpu import pin_one_core
from pipeline.tables.format import markdown
from stemsolver.geometry.curves import curve_distance

from results import machine

LADDER = (0.02, 0.01, 0.005, 0.0025, 0.00125)
VARIANTS = (("rotation", 1), ("rotation", 2), ("rotation", 4), ("midpoint", 1), ("strang", 1))
TOLERANCES = (1e-3, 1e-4)


def measure(name: str, repeats: int, log) -> pd.DataFrame:
    """The rows of one scene: each plain run, then each extrapolated pair."""
    scene, model, base = load_scene(name)
    clock = time.perf_counter()
    options = lambda scheme, ds, m: dataclasses.replace(base, scheme=scheme, ds=ds, dt=ds / m)
    ref = run(scene, model, options(REFERENCE_SCHEME, REFERENCE_DS, REFERENCE_M))
    check = run(scene, model, options(REFERENCE_SCHEME, 2 * REFERENCE_DS, REFERENCE_M))
    own = curve_distance(check.last.P, ref.last.P)
    log(f"{name}: reference {ref.status}, its distance to the run at 2 ds {own:.2e}, {time.perf_counter() - clock:.0f} s")
    rows = []
    for scheme, m in VARIANTS:
        outs = [run(scene, model, options(scheme, ds, m), repeats) for ds in LADDER]
        for ds, out in zip(LADDER, outs):
            rows.append({"scene": name, "method": variant_label(scheme, m), "ds": ds, "cpu_s": out.cpu_seconds,
                         "err_curve": errors(out, ref)["curve"], "err_tip": errors(out, ref)["tip"],
                         "status": out.status})
        for ds, coarse, fine in zip(LADDER, outs, outs[1:]):
            P = extrapolated(fine.last.P, coarse.last.P, 1)
            rows.append({"scene": name, "method": f"{variant_label(scheme, m)} extrapolated", "ds": ds,
                         "cpu_s": coarse.cpu_seconds + fine.cpu_seconds, "err_curve": curve_distance(P, ref.last.P),
                         "err_tip": float(np.linalg.norm(P[-1] - ref.last.P[-1])),
                         "status": f"{coarse.status}/{fine.status}"})
        log(f"  {variant_label(scheme, m)}: " + " ".join(f"{r['err_curve']:.1e}" for r in rows[-2 * len(LADDER) + 1:]))
    frame = pd.DataFrame(rows)
    frame["reference_distance"] = own
    return frame


def cheapest(frame: pd.DataFrame) -> pd.DataFrame:
    """For each scene and tolerance: the cheapest plain run and the cheapest pair whose curve error reaches it."""
    rows = []
    for (scene, tol) in ((s, t) for s in dict.fromkeys(frame.scene) for t in TOLERANCES):
        for kind, chosen in (("plain", ~frame.method.str.endswith("extrapolated")),
                             ("extrapolated", frame.method.str.endswith("extrapolated"))):
            ok = frame[(frame.scene == scene) & chosen & (frame.err_curve <= tol)]
            best = ok.loc[ok.cpu_s.idxmin()] if len(ok) else None
            rows.append({"scene": scene, "tolerance": tol, "kind": kind,
                         "method": None if best is None else best.method, "ds": None if best is None else best.ds,
                         "cpu_s": None if best is None else best.cpu_s,
                         "err_curve": None if best is None else best.err_curve})
    return pd.DataFrame(rows)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", nargs="+", default=["simulation1", "simulation2"])
    parser.add_argument("--repeats", type=int, default=1, help="runs timed per resolution, the median kept")
    args = parser.parse_args(argv)
    pin_one_core()
    print(f"# {machine()}; one core, median of {args.repeats}; 1-min load average {os.getloadavg()[0]:.1f} at the "
          f"start, {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}")
    frame = pd.concat([measure(name, args.repeats, lambda line: print(line, flush=True)) for name in args.scenes],
                      ignore_index=True)
    print(markdown(frame), markdown(cheapest(frame)), sep="\n")
    print(f"# load {os.getloadavg()[0]:.1f} at the end")
    return 0


if __name__ == "__main__":
    sys.exit(main())
