"""Accuracy on demand: a ladder of resolutions run until the final curve meets a tolerance.

With ``SolverOptions.tolerance`` = TOL the resolution is not given but found.
The levels are runs of one scheme at ds_0 > ds_1 > ... (coarse to fine) with
dt_j = ds_j / m, m the dt ratio of the variant: the first three planned at
(4 h, 2 h, h), each later one refined from the last by r_j = ds_{j-1} / ds_j.
The error is that of the final curve: e_j = max over arc length of |P_j - P_ref|
at T, on matched arc length (:func:`stemsolver.geometry.curves.curve_distance`).
From the differences between successive levels, d_j = |P_j - P_{j-1}|, three
levels give the observed order and the Richardson estimate of the finest one's
error: e_j ~ C ds_j^p makes d_j ~ (r_j^p - 1) e_j, so

    d_{j-1} / d_j = r_j^p (r_{j-1}^p - 1) / (r_j^p - 1)    (p = log2(d_{j-1} / d_j) at r = 2),
    e_j ~ d_j / (r_j^clip(p, q_low, q) - 1);

q_low is the order of the scheme's error at fine resolutions (its design order
on free growth, 1 with contact), q the order it can give, its design order in
dt, and with contact at most CONTACT_ORDER (the error is
C1 dt + C2 ds^2 + ...: the push-out (pig) is a projection split off the regular
step (41), first order, while the second-order part of the regular step is
still visible between the levels); an observed order above q is the decay of a
coarser level's pre-asymptotic error, not the finer one's rate, and one below
q_low a coarse level's error that has not yet begun to fall at its rate.  The levels are in the
asymptotic range when the three of them completed with the same outcome
(the discrete measures of :func:`stemsolver.run.outcomes.outcome_measures`) and
p lies in [ORDER_LOW, q + ORDER_SLACK] (with contact the differences between
levels are irregular: contact begins at a step of the grid).  The ladder stops ``resolved`` when
the levels are in that range and the estimate is <= TOL; otherwise it adds a
finer level: where only the estimate is too large, at the ds the estimate's own
error model predicts to reach PLAN_MARGIN x TOL, e_j (ds / ds_j)^p, the ratio
kept within [MIN_REFINE, MAX_REFINE] = [1.5, 2] (a level a third finer than
the last costs about 2.5 times the last where halving costs 4 times); otherwise
halved.  It goes on until the next level would pass the step or memory limits of
:meth:`stemsolver.SolverOptions.validate` or MAX_LEVELS levels ran; then it
stops ``unresolved`` with the reason.

The first ladder (:func:`plan`) comes from the costs the accuracy study measured
(``costs.csv`` beside this module, written by ``python -m pipeline.studies
accuracy``): for the study scene of the run's kind (:func:`study_scene`), the
error e(ds) of each variant (scheme, dt ratio) is interpolated in log-log
between its measured resolutions, and beyond them continued at its last
observed order; the finest level h is the largest ds with e(h) <= PLAN_MARGIN x TOL, and
the ladder is (4 h, 2 h, h), made finer where 4 h is coarser than the scene allows
(:func:`check_resolution`) or, with contact, than the study measured (the
differences of coarser levels are not yet those of the asymptotic range).  With ``scheme = "auto"`` the variant is the one
whose predicted ladder costs least CPU (sum of the interpolated CPU seconds of
its three levels); otherwise the given scheme at the dt ratio that costs least.
"""
from __future__ import annotations

import csv
import dataclasses
import math
import time
from collections import deque
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterator

import numpy as np
from scipy.optimize import brentq

from ..errors import ConfigError
from ..geometry.curves import curve_distance
from ..problem.model import Model, Scene, SolverOptions, active_effects, check_resolution
from ..regular.schemes import SCHEME_CLASSES
from .outcomes import outcome_measures
from .records import Status, StepBlock

#: The costs the accuracy study measured: one row per study scene, variant and ds.
COSTS_FILE = Path(__file__).with_name("costs.csv")
#: The range of observed orders accepted as asymptotic: [ORDER_LOW, q + ORDER_SLACK].
ORDER_LOW, ORDER_SLACK = 0.5, 1.5
#: Levels one ladder may run, and the levels of its first estimate.
MAX_LEVELS, FIRST_LEVELS = 5, 3
#: The refinement ratio between successive levels of the plan, and of a refinement that is not predicted.
RATIO = 2.0
#: The ratios a predicted refinement is kept within: below MIN_REFINE the difference of two levels is of the
#: size of its irregular part (contact begins at a step of the grid) and the estimate d / (r^p - 1) magnifies
#: it; MAX_REFINE = RATIO: never further than halving, so a ladder costs at most what one of halvings would
#: (the plan's longest-ladder cost holds) and the observed order is not carried over more than a factor 2.
MIN_REFINE, MAX_REFINE = 1.5, RATIO
#: The orders the observed order of unequal ratios is searched in.
ORDER_SEARCH = 20.0
#: The finest planned level is predicted to reach PLAN_MARGIN x the tolerance: the estimate of a level
#: predicted at the tolerance itself exceeds it about half the time (its chord error counts at 4/3: the
#: estimate leans high), and a level more costs 4 times the last.
PLAN_MARGIN = 0.6


#: With contact, the highest order a second-order scheme is taken to give between levels: the push-out's
#: splitting is first order, the regular step's part second order, and between the study's levels the two
#: mix (Simulation 2 with midpoint at dt = ds / 4: orders 1.5-2 at ds 0.02 ... 0.005).
CONTACT_ORDER = 1.5


def scheme_order(scheme: str, effects: frozenset[str] = frozenset()) -> float:
    """q: the highest order the scheme can give, its design order in dt (:mod:`stemsolver.regular.schemes`),
    at most CONTACT_ORDER with contact."""
    order = SCHEME_CLASSES[scheme].order
    return min(order, CONTACT_ORDER) if "contact" in effects else order


def estimate_orders(scheme: str, effects: frozenset[str]) -> tuple[float, float]:
    """(q_low, q): the orders the estimate takes the observed order within, from the order of the scheme's
    error at fine resolutions to the highest it can give between levels."""
    return float(asymptotic_order(scheme, effects)), float(scheme_order(scheme, effects))


def asymptotic_order(scheme: str, effects: frozenset[str]) -> int:
    """The order of the scheme's error at fine resolutions: 1 with contact (the splitting error of the
    push-out (pig)), else its design order."""
    return 1 if "contact" in effects else scheme_order(scheme)


def log_difference_ratio(p: float, r_coarse: float, r_fine: float) -> float:
    """log(d_coarse / d_fine) of levels whose errors are C ds^p, refined by ``r_coarse`` then ``r_fine``:
    log(r_fine^p (r_coarse^p - 1) / (r_fine^p - 1)), continued at p = 0 by its limit."""
    if p == 0:
        return math.log(math.log(r_coarse) / math.log(r_fine))
    return p * math.log(r_fine) + math.log(math.expm1(p * math.log(r_coarse)) / math.expm1(p * math.log(r_fine)))


def observed_order(coarse: float, fine: float, r_coarse: float = RATIO, r_fine: float = RATIO) -> float:
    """p of two successive differences d_coarse, d_fine of levels refined by ``r_coarse`` then ``r_fine``: the root
    of :func:`log_difference_ratio` = log(d_coarse / d_fine), log_r(d_coarse / d_fine) at equal ratios (NaN when
    a difference is not positive or no p in [-ORDER_SEARCH, ORDER_SEARCH] fits)."""
    if not (coarse > 0 and fine > 0):
        return math.nan
    target = math.log(coarse / fine)
    if r_coarse == r_fine:
        return target / math.log(r_fine)
    lo, hi = (log_difference_ratio(p, r_coarse, r_fine) - target for p in (-ORDER_SEARCH, ORDER_SEARCH))
    if lo * hi > 0:
        return math.nan
    return brentq(lambda p: log_difference_ratio(p, r_coarse, r_fine) - target, -ORDER_SEARCH, ORDER_SEARCH,
                  xtol=1e-12)


def richardson(difference: float, order: float, ratio: float = RATIO) -> float:
    """The error of the finer of two levels (ds and ds / ``ratio``) whose final curves differ by ``difference``,
    at order p: difference / (ratio^p - 1)."""
    return difference / (ratio ** order - 1.0)


def outcome(P: np.ndarray, obstacles: tuple) -> tuple:
    """The discrete outcome of a final curve: the yes/no and side measures of Section 7."""
    return tuple(sorted((k, v) for k, v in outcome_measures(P, obstacles).items()
                        if isinstance(v, (bool, np.bool_, str))))


@dataclass(frozen=True)
class Costs:
    """The study's measurements: rows of scene, T, contact, clinging, scheme, dt_ratio, ds, cpu_s, err_curve."""

    rows: tuple[dict, ...]

    @classmethod
    def load(cls, path: Path = COSTS_FILE) -> "Costs":
        with open(path, newline="") as f:
            rows = [{k: (v if k == "scheme" or k == "scene" else
                         v == "True" if k in ("contact", "clinging") else float(v)) for k, v in row.items()}
                    for row in csv.DictReader(f)]
        return cls(tuple(rows))

    def scenes(self) -> dict[str, tuple[float, bool, bool]]:
        return {r["scene"]: (r["T"], r["contact"], r["clinging"]) for r in self.rows}

    def variants(self, scene: str) -> list[tuple[str, int]]:
        return list(dict.fromkeys((r["scheme"], int(r["dt_ratio"])) for r in self.rows if r["scene"] == scene))

    def line(self, scene: str, scheme: str, m: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """ds (decreasing), CPU seconds and curve errors of one variant's runs in one scene."""
        rows = sorted((r for r in self.rows if r["scene"] == scene and r["scheme"] == scheme
                       and int(r["dt_ratio"]) == m and np.isfinite(r["err_curve"]) and r["err_curve"] > 0),
                      key=lambda r: -r["ds"])
        return tuple(np.array([r[k] for r in rows]) for k in ("ds", "cpu_s", "err_curve"))


def study_scene(costs: Costs, effects: frozenset[str], T: float) -> str:
    """The study scene like the run: the same contact and clinging, the final time nearest T."""
    kind = ("contact" in effects, "clinging" in effects)
    same = {name: t for name, (t, *k) in costs.scenes().items() if tuple(k) == kind}
    if not same:
        raise ConfigError("solver.tolerance", f"the accuracy study has no scene with contact={kind[0]}, "
                          f"clinging={kind[1]}", "rerun python -m pipeline.studies accuracy")
    return min(same, key=lambda name: abs(same[name] - T))


def loglog(x: np.ndarray, xs: np.ndarray, ys: np.ndarray, low: float, high: float) -> np.ndarray:
    """y(x) interpolated in log-log through (xs, ys) (xs decreasing), continued beyond them at the slope of the
    last two (first two) points, clamped to [low, high]."""
    lx, ly = np.log(xs[::-1]), np.log(ys[::-1])
    slope_fine = np.clip((ly[1] - ly[0]) / (lx[1] - lx[0]), low, high)
    slope_coarse = np.clip((ly[-1] - ly[-2]) / (lx[-1] - lx[-2]), low, high)
    lxq = np.log(x)
    y = np.interp(lxq, lx, ly)
    y = np.where(lxq < lx[0], ly[0] + slope_fine * (lxq - lx[0]), y)
    y = np.where(lxq > lx[-1], ly[-1] + slope_coarse * (lxq - lx[-1]), y)
    return np.exp(y)


@dataclass(frozen=True)
class Prediction:
    """A variant's predicted finest level h, the CPU seconds of one run that reaches the tolerance and of its
    ladder (4 h, 2 h, h) in the study scene, the coarsest ds the study measured it at, and the CPU seconds of
    the longest ladder: the planned levels and the finer ones a ladder may add, MAX_LEVELS in all, each at half
    the last ds (a refinement predicted from the estimate goes to between 1/2 and 2/3 of it: as costly or less)."""

    scheme: str
    dt_ratio: int
    ds: float
    run_cpu_s: float
    cpu_s: float
    coarsest: float
    cpu_s_longest: float


#: The ds of the search for the finest level: 0.1 down to 1e-8, 64 per factor 10.
SEARCH_DS = np.logspace(-1, -8, 449)


def predict(costs: Costs, scene: str, scheme: str, m: int, tolerance: float, effects: frozenset[str]) -> Prediction | None:
    """The variant's prediction for a tolerance: the largest ds at which its interpolated error is <= tolerance
    and the CPU seconds of one run there; the finest level h of its ladder, that ds or, with contact, at most
    a quarter of the coarsest ds the study measured (with contact the differences of coarser levels are not
    yet those of the asymptotic range), and the ladder's CPU seconds.  None when no ds reaches it."""
    ds, cpu, err = costs.line(scene, scheme, m)
    if len(ds) < 2:
        return None
    e = loglog(SEARCH_DS, ds, err, ORDER_LOW, asymptotic_order(scheme, effects))
    ok = np.nonzero(e <= tolerance)[0]
    if not len(ok):
        return None
    reach = float(SEARCH_DS[ok[0]])
    h = min(reach, ds[0] / RATIO ** (FIRST_LEVELS - 1)) if "contact" in effects else reach
    levels = h * RATIO ** np.arange(FIRST_LEVELS - MAX_LEVELS, FIRST_LEVELS)  # the added ones, then the planned
    seconds = loglog(np.array([reach, *levels]), ds, cpu, -3.0, -1.0)  # a run's cost: steps x nodes, ds^-1 ... ds^-3
    return Prediction(scheme, m, h, float(seconds[0]), float(seconds[1 + MAX_LEVELS - FIRST_LEVELS:].sum()),
                      float(ds[0]), float(seconds[1:].sum()))


@dataclass(frozen=True)
class Level:
    """One run of a ladder: its resolution, how it ended, its final curve and outcome, its CPU seconds, and
    (from the second level on) its distance to the previous level, the observed order and the estimate."""

    ds: float
    dt: float
    status: str
    steps: int
    cpu_seconds: float
    P: np.ndarray | None
    outcome: tuple
    difference: float = math.nan
    order: float = math.nan
    estimate: float = math.nan
    ratio: float = math.nan  # ds of the previous level / ds of this one

    def row(self, index: int) -> dict:
        """The level as a row of the levels table."""
        return {"level": index, "ds": self.ds, "dt": self.dt, "status": self.status, "steps": self.steps,
                "cpu_s": self.cpu_seconds, "ratio": self.ratio, "difference": self.difference, "order": self.order,
                "estimate": self.estimate}


def compare(previous: Level, level: Level, orders: tuple[float, float]) -> Level:
    """``level`` with its refinement ratio and difference to the coarser ``previous`` level, the observed order p
    of the two last differences and the Richardson estimate of its error at p clipped to ``orders`` = (q_low, q), the range
    of orders the scheme can give (:func:`estimate_orders`; NaN where a level has no final curve).

    The difference is the coarser polygon's distance from the finer one at the finer one's nodes, the
    nodes of both (ds halves): the max over arc length of |P_2h - P_h| of the two polygons, as the
    error of a level is measured against a reference, with the chord error of the coarser between
    its nodes included."""
    if level.P is None or previous.P is None:
        return level
    difference, ratio = curve_distance(previous.P, level.P), previous.ds / level.ds
    order = observed_order(previous.difference, difference, previous.ratio, ratio)
    if difference == 0:  # the levels agree to the last bit: a solution the grids resolve exactly
        return dataclasses.replace(level, difference=0.0, order=order, estimate=0.0, ratio=ratio)
    return dataclasses.replace(level, difference=difference, order=order, ratio=ratio,
                               estimate=richardson(difference, float(np.clip(order, *orders)), ratio)
                               if math.isfinite(order) else math.nan)


class Ladder:
    """The ladder of a run with ``options.tolerance``: its levels' options, and the verdict from their results.

    ``next_options()`` gives the options of the next level, or None when the ladder is done; ``add(level)``
    takes the level's result.  ``status`` is ``resolved`` or ``unresolved`` once done, ``reason`` says why.
    """

    def __init__(self, scene: Scene, model: Model, options: SolverOptions, costs: Costs | None = None):
        self.scene, self.model, self.options = scene, model, options
        self.effects = active_effects(scene, model)
        self.costs = Costs.load() if costs is None else costs
        self.study = study_scene(self.costs, self.effects, options.T)
        self.prediction = choose(self.costs, self.study, options.scheme, PLAN_MARGIN * options.tolerance,
                                 self.effects)
        self.scheme, self.dt_ratio = self.prediction.scheme, self.prediction.dt_ratio
        self.q = scheme_order(self.scheme, self.effects)
        finest = self.prediction.ds
        coarsest = min(finest * RATIO ** (FIRST_LEVELS - 1), resolution_limit(scene, model, options))
        self.ds = [coarsest / RATIO ** j for j in range(FIRST_LEVELS)]  # of the levels run and the next
        self.planned = FIRST_LEVELS
        self.levels: list[Level] = []
        self.status: str | None = None
        self.reason = ""
        self.check_limits(self.level_options(FIRST_LEVELS - 1))

    def level_options(self, j: int) -> SolverOptions:
        ds = self.ds[j]
        return dataclasses.replace(self.options, scheme=self.scheme, ds=ds, dt=ds / self.dt_ratio,
                                   tolerance=None, error_estimate=False)

    def check_limits(self, options: SolverOptions) -> None:
        """Refuse a ladder whose finest planned level passes the step or memory limits, naming the limit, and
        one whose coarsest is too coarse for the scene (:func:`check_resolution`)."""
        check_resolution(self.scene, self.model, self.level_options(0))
        try:
            options.validate(self.scene.stem.birth_time(self.model.alpha))
        except ConfigError as error:
            raise ConfigError("solver.tolerance", f"{self.options.tolerance:g} needs ds = {options.ds:.3g}, "
                              f"dt = {options.dt:.3g} ({self.scheme}, from the accuracy study's {self.study}), "
                              f"and {str(error).split(': ', 1)[1].split('; ')[0]}",
                              "give a larger tolerance, or solver.force=true to run anyway") from None

    @property
    def done(self) -> bool:
        return self.status is not None

    def next_options(self) -> SolverOptions | None:
        """The options of the next level, None when the ladder is done."""
        if self.done:
            return None
        return self.level_options(len(self.levels))

    def add(self, level: Level) -> Level:
        """Take a level's result; it returns the level with its difference, order and estimate, and decides."""
        if self.levels:
            level = compare(self.levels[-1], level, estimate_orders(self.scheme, self.effects))
        self.levels.append(level)
        self.decide()
        return level

    def decide(self) -> None:
        last = self.levels[-1]
        if last.status != Status.COMPLETED and len(self.levels) >= self.planned:
            self.status, self.reason = "unresolved", f"level {len(self.levels) - 1} (ds = {last.ds:.3g}) {last.status}"
            return
        if len(self.levels) < FIRST_LEVELS:
            return
        trio, predicted = self.levels[-FIRST_LEVELS:], False
        if any(lv.status != Status.COMPLETED for lv in trio):
            why = "a level did not complete"
        elif len({lv.outcome for lv in trio}) > 1:
            why = "the outcome changes between levels"
        elif last.estimate == 0:
            self.status, self.reason = "resolved", "the levels agree exactly"
            return
        elif not ORDER_LOW <= last.order <= self.q + ORDER_SLACK:
            why = (f"observed order {last.order:.2f} outside [{ORDER_LOW:g}, {self.q + ORDER_SLACK:g}] "
                   f"(the scheme gives order {self.q:g})")
        elif last.estimate <= self.options.tolerance:
            self.status, self.reason = "resolved", ""
            return
        else:
            why, predicted = f"estimate {last.estimate:.3g} > tolerance {self.options.tolerance:g}", True
        self.ds.append(last.ds / self.refinement(last, predicted))
        following = self.level_options(len(self.levels))
        if len(self.levels) >= MAX_LEVELS:
            self.status, self.reason = "unresolved", f"{why} after {len(self.levels)} levels (limit {MAX_LEVELS})"
            return
        try:
            following.validate(self.scene.stem.birth_time(self.model.alpha))
        except ConfigError as error:
            self.status, self.reason = "unresolved", f"{why}; a finer level passes a limit: {error}"
            return
        self.reason = why

    def refinement(self, last: Level, predicted: bool) -> float:
        """The ratio ds_last / ds_next of the next level: where ``predicted`` (the levels are asymptotic, only
        the estimate too large), the one at which the estimate's model e (ds / ds_last)^p reaches PLAN_MARGIN x
        the tolerance, within [MIN_REFINE, MAX_REFINE]; otherwise RATIO."""
        if not predicted:
            return RATIO
        order = float(np.clip(last.order, *estimate_orders(self.scheme, self.effects)))
        wanted = (last.estimate / (PLAN_MARGIN * self.options.tolerance)) ** (1.0 / order)
        return float(np.clip(wanted, MIN_REFINE, MAX_REFINE))

    @property
    def final(self) -> Level:
        return self.levels[-1]

    def summary(self) -> dict:
        """The summary's columns of the ladder."""
        final = self.final
        return {"tolerance": self.options.tolerance, "ladder_status": self.status, "ladder_reason": self.reason,
                "ladder_scheme": self.scheme, "ladder_dt_ratio": self.dt_ratio, "ladder_study_scene": self.study,
                "estimate_curve": final.estimate, "observed_order": final.order, "ds_chosen": final.ds,
                "dt_chosen": final.dt, "levels": len(self.levels),
                **{f"cpu_s_level{j}": lv.cpu_seconds for j, lv in enumerate(self.levels)},
                "cpu_s_ladder": sum(lv.cpu_seconds for lv in self.levels)}


def resolution_limit(scene: Scene, model: Model, options: SolverOptions) -> float:
    """The coarsest ds :func:`check_resolution` accepts for the scene (bisected down from 0.1 over factors of 2)."""
    ds = 0.1
    while True:
        try:
            check_resolution(scene, model, dataclasses.replace(options, ds=ds, dt=None, scheme="midpoint"))
            return ds
        except ConfigError as error:
            if error.field != "solver.ds":
                return ds
            ds /= RATIO


def choose(costs: Costs, study: str, scheme: str, tolerance: float, effects: frozenset[str]) -> Prediction:
    """The variant of the ladder: the cheapest predicted among the given scheme's dt ratios, or (``auto``)
    among all the study's variants."""
    options = [predict(costs, study, s, m, tolerance, effects)
               for s, m in costs.variants(study) if scheme == "auto" or s == scheme]
    options = [p for p in options if p is not None]
    if not options:
        raise ConfigError("solver.tolerance", f"{tolerance:g} is below what the accuracy study's {study} can "
                          f"predict for scheme {scheme}", "give a larger tolerance")
    return min(options, key=lambda p: p.cpu_s)


def run_level(scene: Scene, model: Model, options: SolverOptions,
              on_block: Callable[[StepBlock], None] | None = None) -> Level:
    """Run one level to its final time (each block of steps to ``on_block``) and return its result, with the
    CPU seconds of its steps (its kernels loaded first: :meth:`~stemsolver.run.solver.Simulation.prepare`)."""
    from .solver import Simulation

    sim = Simulation(scene, model, options)
    sim.prepare()
    clock = time.process_time()
    blocks: Iterator[StepBlock] = sim.blocks()
    if on_block is not None:
        blocks = (on_block(steps) or steps for steps in blocks)
    last = deque(blocks, maxlen=1)[0].record(-1)
    done = sim.summary.status == Status.COMPLETED
    return Level(options.ds, options.step, str(sim.summary.status), sim.summary.steps, time.process_time() - clock,
                 last.P if done else None, outcome(last.P, scene.obstacles) if done else ())


def run_ladder(scene: Scene, model: Model, options: SolverOptions, costs: Costs | None = None) -> Ladder:
    """Run the whole ladder of ``options.tolerance`` and return it (levels, status, summary)."""
    ladder = Ladder(scene, model, options, costs)
    while (level_options := ladder.next_options()) is not None:
        ladder.add(run_level(scene, model, level_options))
    return ladder
