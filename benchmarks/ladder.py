"""Accuracy on demand: the ladder of ``solver.tolerance`` (``scheme=auto``) on the study's scenes.

    python benchmarks/ladder.py [--tolerances 1e-2 1e-3 1e-4] [--scenes simulation2_t9 simulation1 free] [--reference]

For each scene (an experiment of ``conf/experiment/``, :data:`pipeline.studies.accuracy.SCENES`) and
tolerance, in one process pinned to one core with single-threaded BLAS, after a warm-up that compiles
(or loads) the kernels: the ladder (:func:`stemsolver.run_ladder`) with ``scheme=auto``, its status,
the variant it took, its levels, the ds and dt chosen, the estimate, with ``--reference`` the true error
of the final curve against a converged reference (``midpoint`` at ds 0.000625, dt = ds / 8, as the
accuracy study's; a minute or more per scene), the
CPU seconds of the whole ladder (``time.process_time``), the cheapest single run of the accuracy study
(``benchmarks/accuracy/accuracy.csv``) that meets the tolerance, and the ratio of the two (target
<= 2).  Targets: Simulation 2 (gamma 7, T 9), 1e-3 in <= 1 s, 1e-4 in <= 5 s, ladder included.
"""
from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import pandas as pd

from pipeline.studies.accuracy import REFERENCE_DS, REFERENCE_M, REFERENCE_SCHEME, load_scene
from pipeline.studies.cpu import pin_one_core
from pipeline.tables.format import markdown
from stemsolver import run_ladder
from stemsolver.geometry.curves import curve_distance
from stemsolver.run.ladder import run_level

HERE = Path(__file__).resolve().parent
TARGETS = {("simulation2_t9", 1e-3): 1.0, ("simulation2_t9", 1e-4): 5.0}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tolerances", nargs="+", type=float, default=[1e-2, 1e-3, 1e-4])
    parser.add_argument("--scenes", nargs="+", default=["simulation2_t9", "simulation1", "free"])
    parser.add_argument("--reference", action="store_true", help="the true error against a converged reference")
    args = parser.parse_args(argv)
    pin_one_core()
    study = pd.read_csv(HERE / "accuracy" / "accuracy.csv")
    rows = []
    for name in args.scenes:
        scene, model, base = load_scene(name)
        run_level(scene, model, dataclasses.replace(base, ds=0.04))  # warm-up: compile or load the kernels
        ref = run_level(scene, model, dataclasses.replace(base, scheme=REFERENCE_SCHEME, ds=REFERENCE_DS,
                                                          dt=REFERENCE_DS / REFERENCE_M)).P if args.reference else None
        for tol in args.tolerances:
            clock = time.process_time()
            ladder = run_ladder(scene, model, dataclasses.replace(base, tolerance=tol, scheme="auto"))
            cpu = time.process_time() - clock
            final = ladder.final
            met = study[(study.scene == name) & (study.err_curve <= tol)].sort_values("cpu_s")
            cheapest = met.cpu_s.iloc[0] if len(met) else float("nan")
            target = TARGETS.get((name, tol))
            rows.append({"scene": name, "tolerance": tol, "status": ladder.status,
                         "variant": f"{ladder.scheme} dt=ds/{ladder.dt_ratio}", "levels": len(ladder.levels),
                         "ds": final.ds, "dt": final.dt, "estimate": final.estimate,
                         "err_true": curve_distance(final.P, ref) if ref is not None and final.P is not None
                         else float("nan"),
                         "cpu_s_ladder": cpu, "cpu_s_levels": " + ".join(f"{lv.cpu_seconds:.3f}" for lv in ladder.levels),
                         "study_cheapest": f"{met.scheme.iloc[0]} ds={met.ds.iloc[0]:g}" if len(met) else "",
                         "study_cpu_s": cheapest, "ratio": cpu / cheapest,
                         "target_s": target if target else "", "met": (cpu <= target) if target else ""})
            print(markdown(pd.DataFrame(rows[-1:])), flush=True)
    print(markdown(pd.DataFrame(rows)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
