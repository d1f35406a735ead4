"""Accuracy against cost: ``python -m pipeline.studies accuracy [--out DIR] [--repeats R]``.

Every scheme of :mod:`stemsolver.regular.schemes` (and ``rotation`` and ``midpoint`` with
dt = ds/2, ds/4) runs on four scenes, each an experiment of ``conf/experiment/`` (:data:`SCENES`),
so that the study measures exactly what ``python -m pipeline +experiment=NAME`` runs,
scene and final time included:

- ``free``: ``free_stem`` (a tilted tree stem, no obstacle);
- ``simulation1``: ``simulation1_left`` (one disc, centre (1.2, 1.5));
- ``simulation2``: ``study/simulation2_t5``, the paper's Simulation 2 (``two_obstacles``,
  gamma = 7) stopped at T = 5;
- ``simulation2_t9``: ``two_obstacles`` itself (T = 9, after the winding).

Each runs on the ladder ds = 0.04 ... 0.0025 (dt = ds / m).  The reference is
the finest run: ``REFERENCE_SCHEME`` at ds = ``REFERENCE_DS``, dt = ds / ``REFERENCE_M``
(with obstacles the O(dt) error of splitting off the push-out dominates, hence the
small dt); its own error is estimated by its distance to the same scheme at twice
its ds and dt (for any order >= 1 that bounds it), and ``reference.csv`` says
whether that estimate is below the smallest error it judges.  Errors at the final
time: the tip position, the max over arc length of |P - P_ref| (both polygons
compared at the reference's node arc lengths), and the penetration rate E / dt
of (Ego) before the last push-out (the depth per unit time the regular step drives
into the obstacles; none without obstacles).  Times are medians of ``--repeats``
runs in this process, after an untimed run of each variant (its kernels compiled or loaded),
pinned to one core with single-threaded BLAS: wall time and
process CPU time (the same on an idle core; the CPU time does not count the waits
of a loaded machine, so the picture uses it).  ``target.csv``: the coarsest ds at
which each scheme (dt = ds) reaches the curve error of the paper's scheme at
ds = 0.005, and the ratio of their times.

The runs are plain solver calls in one process (the configs are composed with
Hydra's compose API, not launched): the timing must see the solver alone, on
one core, without a process start-up per run.  Outputs in ``--out``:
``accuracy.csv``, ``reference.csv``, ``target.csv``, ``reach.csv`` (:func:`reach`: the CPU
seconds one run needs to reach a tolerance 1e-2 ... 1e-5, per scene and variant, and what
``solver.scheme=auto`` plans), ``accuracy.md`` (the four tables, with observed orders between
successive resolutions), ``reach.png`` (that table as a picture), ``accuracy.png``
(curve error against time, one panel per scene, one line per scheme) and
``accuracy.rrd`` (the same series and the page in a Rerun recording, on a ``ds``
sequence); and ``--costs`` (by default the package's ``stemsolver/run/costs.csv``): the
measurements the ladder of ``solver.tolerance`` plans with (:mod:`stemsolver.run.ladder`).
"""
from __future__ import annotations

import argparse
import dataclasses
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from stemsolver import Simulation, SolverOptions, Status, StepRecord
from stemsolver.geometry.curves import curve_distance
from stemsolver.regular.schemes import SCHEME_CLASSES
from stemsolver.run.ladder import COSTS_FILE, Costs, predict

from ..config.build import build
from ..config.compose import compose
from ..tables.format import markdown
from .cpu import pin_one_core

#: The study's scenes (the ``scene`` column of its tables) and the experiment each one runs.
SCENES = {"free": "free_stem", "simulation1": "simulation1_left", "simulation2": "study/simulation2_t5",
          "simulation2_t9": "two_obstacles"}
LADDER = (0.04, 0.02, 0.01, 0.005, 0.0025)
VARIANTS = (("euler", 1), ("rotation", 1), ("rotation", 2), ("rotation", 4), ("midpoint", 1), ("midpoint", 2),
            ("midpoint", 4), ("strang", 1))
#: The tolerances of the table of CPU seconds needed to reach them.
TOLERANCES = (1e-2, 1e-3, 1e-4, 1e-5)
REFERENCE_SCHEME, REFERENCE_M, REFERENCE_DS = "midpoint", 8, 0.000625
PAPER_DS, TARGET_DS = 0.005, (0.2, 0.1, 0.05, 0.04, 0.02, 0.01, 0.005)
METRICS = ("tip", "curve", "E")


def load_scene(name: str):
    """Scene, model and options of a study scene, composed from its experiment config."""
    return build(compose([f"+experiment={SCENES[name]}", "recording=off"], "."))


def variant_label(scheme: str, m: int) -> str:
    return scheme if m == 1 else f"{scheme} dt=ds/{m}"


@dataclass
class Outcome:
    """The final state of a run and its cost."""

    status: str
    steps: int
    seconds: float
    cpu_seconds: float
    last: StepRecord
    dt: float  # the last step's (shorter than dt when T - t0 is not a multiple of it)

    @property
    def penetration_rate(self) -> float:
        return self.last.E_before / self.dt


def run(scene, model, options: SolverOptions, repeats: int = 1) -> Outcome:
    """Run to T ``repeats`` times, keeping only the last record; wall and CPU times are medians."""
    wall, cpu = [], []
    for _ in range(repeats):
        clock, clock_cpu = time.perf_counter(), time.process_time()
        sim = Simulation(scene, model, options)
        previous = last = None
        for record in sim.steps():
            previous, last = last, record
        wall.append(time.perf_counter() - clock)
        cpu.append(time.process_time() - clock_cpu)
    return Outcome(sim.summary.status, sim.summary.steps, float(np.median(wall)), float(np.median(cpu)), last,
                   last.t - previous.t)


def errors(out: Outcome, ref: Outcome, contact: bool = True) -> dict[str, float]:
    """Tip, curve and penetration-rate errors of a run against the reference (E: NaN without obstacles)."""
    return {"tip": float(np.linalg.norm(out.last.tip - ref.last.tip)),
            "curve": curve_distance(out.last.P, ref.last.P),
            "E": abs(out.penetration_rate - ref.penetration_rate) if contact else np.nan}


def observed_order(e: np.ndarray, ratio: float = 2.0) -> np.ndarray:
    """p = log(e_coarse / e_fine) / log(ratio) between successive resolutions (NaN first)."""
    e = np.asarray(e, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.concatenate(([np.nan], np.log(e[:-1] / e[1:]) / np.log(ratio)))


def self_estimate(out: Outcome, coarser: Outcome, contact: bool) -> dict[str, float]:
    """The reference's error estimate: its distance to the same scheme at twice its ds and dt."""
    return errors(coarser, out, contact)


def ladder_rows(name, scene, model, base, ref, variants, ladder, repeats, log) -> pd.DataFrame:
    """One row per variant and ds: errors against ``ref``, cost, and observed orders."""
    table = []
    for scheme, m in variants:
        run(scene, model, dataclasses.replace(base, scheme=scheme, ds=ladder[0], dt=ladder[0] / m))  # warm-up: the kernels
        for ds in ladder:
            out = run(scene, model, dataclasses.replace(base, scheme=scheme, ds=ds, dt=ds / m), repeats)
            err = errors(out, ref, bool(scene.obstacles)) if out.status == Status.COMPLETED else dict.fromkeys(METRICS, np.nan)
            table.append({"scene": name, "scheme": variant_label(scheme, m), "dt_ratio": m, "ds": ds, "dt": ds / m,
                          "steps": out.steps, "wall_s": out.seconds, "cpu_s": out.cpu_seconds,
                          "status": out.status, **{f"err_{k}": v for k, v in err.items()}})
        log(f"  {variant_label(scheme, m)}: curve errors " + " ".join(f"{r['err_curve']:.2e}" for r in table[-len(ladder):]))
    frame = pd.DataFrame(table)
    for k in METRICS:
        frame[f"order_{k}"] = frame.groupby("scheme")[f"err_{k}"].transform(lambda e: observed_order(e.to_numpy()))
    return frame


def paper_target(frame: pd.DataFrame, scene, model, base, ref, repeats: int) -> list[dict]:
    """For each scheme (dt = ds): the coarsest ds at which it reaches the curve error of the
    paper's scheme at ds = PAPER_DS, and the ratio of their times."""
    paper = frame[(frame.scheme == "euler") & (frame.ds == PAPER_DS)].iloc[0]
    rows = []
    for scheme in (s for s in SCHEME_CLASSES if s != "euler"):
        for ds in TARGET_DS:
            out = run(scene, model, dataclasses.replace(base, scheme=scheme, ds=ds, dt=ds), repeats)
            err = errors(out, ref, bool(scene.obstacles))["curve"]
            if err <= paper.err_curve:
                break
        rows.append({"scene": frame.scene.iloc[0], "paper_err_curve": paper.err_curve, "paper_cpu_s": paper.cpu_s,
                     "scheme": scheme, "reached": bool(err <= paper.err_curve), "ds": ds, "err_curve": err,
                     "wall_s": out.seconds, "cpu_s": out.cpu_seconds, "time_ratio": out.cpu_seconds / paper.cpu_s})
    return rows


def study(scenes=tuple(SCENES), ladder=LADDER, variants=VARIANTS, repeats: int = 3,
          log=print) -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame]:
    """The accuracy table (scene x scheme x ds), the references' self-estimates, the paper target."""
    rows, refs, targets = [], [], []
    for name in scenes:
        scene, model, base = load_scene(name)
        contact = bool(scene.obstacles)
        reference = lambda ds: dataclasses.replace(base, scheme=REFERENCE_SCHEME, ds=ds, dt=ds / REFERENCE_M)
        clock = time.perf_counter()
        ref, check = run(scene, model, reference(REFERENCE_DS)), run(scene, model, reference(2 * REFERENCE_DS))
        log(f"{name}: reference {REFERENCE_SCHEME} ds={REFERENCE_DS} dt=ds/{REFERENCE_M} {ref.status}, "
            f"{time.perf_counter() - clock:.0f} s")
        frame = ladder_rows(name, scene, model, base, ref, variants, ladder, repeats, log)
        frame["T"], frame["contact"], frame["clinging"] = base.T, contact, model.clinging is not None and contact
        rows.append(frame)
        if PAPER_DS in ladder and ("euler", 1) in variants:
            targets.extend(paper_target(frame, scene, model, base, ref, repeats))
        estimate = self_estimate(ref, check, contact)
        judged = frame[[f"err_{k}" for k in METRICS]].min()
        refs.append({"scene": name, "scheme": REFERENCE_SCHEME, "ds": REFERENCE_DS, "dt": REFERENCE_DS / REFERENCE_M,
                     "status": ref.status, **{f"estimate_{k}": estimate[k] for k in METRICS},
                     **{f"smallest_{k}": float(judged[f"err_{k}"]) for k in METRICS},
                     "converged": bool(all(estimate[k] < judged[f"err_{k}"] for k in ("tip", "curve")))})
    return pd.concat(rows, ignore_index=True), pd.DataFrame(refs), pd.DataFrame(targets)


TABLE_COLUMNS = ["scene", "scheme", "ds", "steps", "wall_s", "cpu_s", "err_tip", "order_tip", "err_curve",
                 "order_curve", "err_E", "order_E"]


COSTS_COLUMNS = ["scene", "T", "contact", "clinging", "scheme", "dt_ratio", "ds", "cpu_s", "err_curve"]


def costs(frame: pd.DataFrame) -> pd.DataFrame:
    """The measurements the ladder of resolutions plans with (:data:`stemsolver.run.ladder.COSTS_FILE`): per
    scene, variant (scheme, dt ratio) and ds, the CPU seconds and the curve error."""
    table = frame.assign(scheme=frame.scheme.str.split().str[0])
    return table.loc[table.status == Status.COMPLETED, COSTS_COLUMNS]


def reach(frame: pd.DataFrame, tolerances=TOLERANCES) -> pd.DataFrame:
    """The CPU seconds one run needs to reach each tolerance on the final curve, per scene and variant:
    interpolated in log-log between the study's resolutions as the ladder does (:func:`stemsolver.run.ladder.predict`),
    NaN below the variant's smallest measured error; the cheapest measured run that meets it; and what the ladder
    with ``scheme=auto`` plans (variant, finest ds, its predicted CPU seconds)."""
    table, rows = Costs(tuple(costs(frame).to_dict("records"))), []
    for name, group in frame.groupby("scene", sort=False):
        effects = frozenset({"contact"} if group.contact.iloc[0] else set())
        for tol in tolerances:
            row = {"scene": name, "tolerance": tol}
            plans = {}
            for label, line in group.groupby("scheme", sort=False):
                scheme, m = label.split()[0], int(line.dt_ratio.iloc[0])
                plans[label] = predict(table, name, scheme, m, tol, effects)
                row[label] = plans[label].run_cpu_s if plans[label] and tol >= line.err_curve.min() else np.nan
            met = group[group.err_curve <= tol].sort_values("cpu_s")
            row["cheapest_run"] = f"{met.scheme.iloc[0]} ds={met.ds.iloc[0]:g}" if len(met) else ""
            row["cheapest_run_cpu_s"] = met.cpu_s.iloc[0] if len(met) else np.nan
            best = min((p for p in plans.values() if p is not None), key=lambda p: p.cpu_s, default=None)
            row["auto"] = "" if best is None else variant_label(best.scheme, best.dt_ratio)
            row["auto_ds"] = np.nan if best is None else best.ds
            row["auto_ladder_cpu_s"] = np.nan if best is None else best.cpu_s
            rows.append(row)
    return pd.DataFrame(rows)


def variant_columns(table: pd.DataFrame) -> list[str]:
    """The variant columns of a :func:`reach` table."""
    return [c for c in table.columns if c not in ("scene", "tolerance") and not c.startswith(("cheapest", "auto"))]


def cheapest(table: pd.DataFrame) -> pd.DataFrame:
    """Scene x tolerance: the fewest CPU seconds of one run that reaches the tolerance, and its variant
    (blank where no variant of the study reaches it)."""
    seconds = table[variant_columns(table)]
    cells = [f"{row.min():.3g} s ({row.idxmin()})" if row.notna().any() else "" for _, row in seconds.iterrows()]
    return (table.assign(cell=cells).pivot(index="scene", columns="tolerance", values="cell")
            .sort_index(axis=1, ascending=False).reindex(list(dict.fromkeys(table.scene))).reset_index()
            .rename(columns=lambda c: c if c == "scene" else f"{c:g}"))


def plot_reach(table: pd.DataFrame, path: Path) -> None:
    """Log-log CPU seconds of one run against the tolerance it reaches, one panel per scene, one line per variant."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scenes = list(dict.fromkeys(table.scene))
    labels = variant_columns(table)
    fig, axes = plt.subplots(1, len(scenes), figsize=(4.6 * len(scenes), 4.4), squeeze=False, sharey=True)
    for ax, name in zip(axes[0], scenes):
        rows = table[table.scene == name]
        for label in labels:
            ax.loglog(rows.tolerance, rows[label], "o-", label=label, ms=4)
        ax.set(title=name, xlabel="tolerance on max_s |P - P_ref| at T", ylabel="CPU seconds of one run (one core)")
        ax.invert_xaxis()
        ax.grid(True, which="both", alpha=0.3)
    axes[0][0].legend(fontsize=7)
    fig.suptitle("CPU seconds needed to reach a tolerance (interpolated between the study's resolutions)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def report(frame: pd.DataFrame, refs: pd.DataFrame, targets: pd.DataFrame, reached: pd.DataFrame) -> str:
    """The Markdown page: the CPU seconds to reach a tolerance, the table, the references' self-estimates and
    the paper target."""
    return ("## CPU seconds needed to reach a tolerance\n\n" + markdown(cheapest(reached))
            + "\nPer variant, and what `solver.scheme=auto` plans (its finest ds and its ladder's predicted CPU "
              "seconds):\n\n" + markdown(reached)
            + "\n## Accuracy against cost\n\n" + markdown(frame, TABLE_COLUMNS)
            + "\n## Reference solutions (finest run) and their self-estimates\n\n" + markdown(refs)
            + "\n## Each scheme (dt = ds) against the paper's scheme at ds = 0.005\n\n" + markdown(targets))


def plot(frame: pd.DataFrame, refs: pd.DataFrame, path: Path) -> None:
    """Log-log curve error against time on one core, one panel per scene, one line per scheme."""
    import matplotlib
    import matplotlib.ticker
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scenes = list(dict.fromkeys(frame.scene))
    fig, axes = plt.subplots(1, len(scenes), figsize=(5.2 * len(scenes), 4.6), squeeze=False)
    for ax, name in zip(axes[0], scenes):
        for label, group in frame[frame.scene == name].groupby("scheme", sort=False):
            ax.loglog(group.cpu_s, group.err_curve, "o-", label=label, ms=4)
        estimate = refs.set_index("scene").loc[name, "estimate_curve"]
        ax.axhline(estimate, color="grey", ls=":", lw=1, label="reference self-estimate")
        ax.set(title=name, xlabel="time per run on one core [s] (median CPU time)", ylabel="max_s |P - P_ref| at T")
        ax.grid(True, which="both", alpha=0.3)
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    axes[0][0].legend(fontsize=8)
    fig.suptitle("Accuracy against cost: ds = 0.04 ... 0.0025 along each line (left to right)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def record(frame: pd.DataFrame, page: str, path: Path) -> None:
    """The same series in a Rerun recording: errors and times on the ``ds`` sequence (0 = coarsest)."""
    import rerun as rr

    rec = rr.RecordingStream(application_id="stemgrowth_accuracy")
    rec.save(str(path))
    rec.log("/table", rr.TextDocument(page, media_type="text/markdown"), static=True)
    for (name, label), group in frame.groupby(["scene", "scheme"], sort=False):
        for level, row in enumerate(group.itertuples()):
            rec.set_time("ds", sequence=level)
            for metric in ("err_tip", "err_curve", "err_E", "wall_s", "cpu_s"):
                value = getattr(row, metric)
                if np.isfinite(value):
                    rec.log(f"/{name}/{metric}/{label.replace(' ', '_')}", rr.Scalars(value))
    rec.flush(timeout_sec=10)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m pipeline.studies accuracy", description=(
        "Accuracy against cost: every scheme on a ladder of resolutions, errors against a converged reference, "
        "CPU time on one core."))
    parser.add_argument("--out", type=Path, default=Path("benchmarks/accuracy"),
                        help="where the tables and pictures go (default: %(default)s)")
    parser.add_argument("--repeats", type=int, default=3, help="runs timed per resolution, the median kept "
                                                               "(default: %(default)s)")
    parser.add_argument("--costs", type=Path, default=COSTS_FILE,
                        help="where the costs the ladder plans with go (default: the package's %(default)s)")
    parser.add_argument("--scenes", nargs="+", choices=list(SCENES), default=list(SCENES),
                        help="the scenes, each an experiment of conf/experiment/ (default: all)")
    args = parser.parse_args(argv)
    pin_one_core()
    args.out.mkdir(parents=True, exist_ok=True)
    frame, refs, targets = study(args.scenes, repeats=args.repeats)
    frame.to_csv(args.out / "accuracy.csv", index=False)
    refs.to_csv(args.out / "reference.csv", index=False)
    targets.to_csv(args.out / "target.csv", index=False)
    costs(frame).to_csv(args.costs, index=False)
    reached = reach(frame)
    reached.to_csv(args.out / "reach.csv", index=False)
    page = report(frame, refs, targets, reached)
    (args.out / "accuracy.md").write_text(page)
    plot(frame, refs, args.out / "accuracy.png")
    plot_reach(reached, args.out / "reach.png")
    record(frame, page, args.out / "accuracy.rrd")
    print(markdown(cheapest(reached)), markdown(refs), markdown(targets), sep="\n")
    return 0
