"""Model parameters, the scene, solver options, and the effects a run needs.

``Model`` holds the constants of (PSD)/(PSD2): the stiffness exponent beta, the
gravity response kappa, the clinging function eta of Section 7 and the
elongation rate alpha (alpha = inf is the paper's main case, d ell = d sigma).
``Scene`` holds the obstacles and the initial stem.  ``SolverOptions`` holds the
grid, the time step, the scheme and the push-out tolerances.
``active_effects`` decides which pieces of the model are evaluated at all: a
scene simulates only what it calls for.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError, require_finite, require_positive
from .initial import CurveStem, StraightStem
from ..shapes.base import Obstacle

EFFECTS = ("gravity", "clinging", "elongation", "contact")
BOUNDARY_TOL = 1e-12  # an initial stem this deep in an obstacle touches it: rounding of a boundary point


@dataclass(frozen=True)
class Clinging:
    """The clinging potential psi(x) = eta(d(x, Omega)) with the eta of Section 7:

    eta(d) = gamma (1 - e^{-d}) for 0 <= d < delta0, and gamma (1 - e^{-delta0})
    for d >= delta0, so grad psi = gamma e^{-d} n below delta0 and 0 above.

    gamma: strength of the vine's response to an obstacle (F2) [1/time];
    delta0: the distance within which the vine feels an obstacle [length].
    """

    gamma: float = 0.0
    delta0: float = 0.05

    def validate(self, prefix: str) -> None:
        require_finite(f"{prefix}.gamma", self.gamma)
        if self.gamma < 0:
            raise ConfigError(f"{prefix}.gamma", f"{self.gamma} < 0", "give a clinging strength >= 0")
        require_positive(f"{prefix}.delta0", self.delta0)

    def eta(self, d: np.ndarray) -> np.ndarray:
        return self.gamma * (1.0 - np.exp(-np.minimum(d, self.delta0)))

    def eta_prime(self, d: np.ndarray) -> np.ndarray:
        return np.where(d < self.delta0, self.gamma * np.exp(-d), 0.0)


@dataclass(frozen=True)
class Model:
    """Constants of the growth model.

    beta: stiffness exponent, older cells bend as e^{-beta (t - sigma)} [1/time];
    kappa: strength of the response to gravity (F1) [1/time];
    clinging: the vine's response (F2), None for a tree stem;
    alpha: elongation rate of (dL), (PP), inf: a cell keeps the length it is born with [1/time];
    c1, c2: twist and bend weights of the push-out energy (E33)/(E35) [-].

    Lengths and times share one unit: the tip grows at speed 1, so t is the length grown.
    """

    beta: float = 0.5
    kappa: float = 1.0
    clinging: Clinging | None = None
    alpha: float = math.inf
    c1: float = 1.0
    c2: float = 1.0

    def validate(self, prefix: str = "model") -> None:
        require_finite(f"{prefix}.beta", self.beta)
        if self.beta < 0:
            raise ConfigError(f"{prefix}.beta", f"{self.beta} < 0", "give a stiffness exponent >= 0")
        require_finite(f"{prefix}.kappa", self.kappa)
        if math.isnan(self.alpha) or not self.alpha > 0:
            raise ConfigError(f"{prefix}.alpha", f"{self.alpha} must be > 0", "give a positive rate, or inf for no elongation")
        require_positive(f"{prefix}.c1", self.c1)
        require_positive(f"{prefix}.c2", self.c2)
        if self.clinging is not None:
            self.clinging.validate(prefix)


@dataclass(frozen=True)
class Scene:
    """Obstacles and the initial stem P(t0, .), grown during [0, t0] (t0 of (L) for its length)."""

    stem: StraightStem | CurveStem
    obstacles: tuple[Obstacle, ...] = ()

    @property
    def dim(self) -> int:
        return self.stem.dim

    def validate(self, prefix: str = "scene") -> None:
        self.stem.validate(f"{prefix}.stem")
        if self.dim not in (2, 3):
            raise ConfigError(f"{prefix}.stem", f"has dimension {self.dim}", "give a planar (2) or spatial (3) stem")
        origin = np.zeros((1, self.dim))
        samples = self.stem.sample()[1:]
        for i, obstacle in enumerate(self.obstacles):
            where = f"{prefix}.obstacles[{i}]"
            obstacle.validate(where)
            if obstacle.dim != self.dim:
                raise ConfigError(where, f"is {obstacle.dim}D in a {self.dim}D scene", "give shapes of the stem's dimension")
            if obstacle.sdist(origin)[0][0] <= 0:
                raise ConfigError(where, "its closure contains the root P(t,0) = 0", "move it away from the origin")
        self.check_outside(samples, prefix)

    def check_outside(self, points: np.ndarray, prefix: str = "scene") -> None:
        """Refuse points of the initial stem (the given curve, or the nodes built from it) inside
        an obstacle deeper than BOUNDARY_TOL (ovP)."""
        for i, obstacle in enumerate(self.obstacles):
            phi = obstacle.sdist(points)[0]
            if phi.min() < -BOUNDARY_TOL:
                j = int(np.argmin(phi))
                raise ConfigError(
                    f"{prefix}.obstacles[{i}]",
                    f"the initial stem enters it (depth {-phi[j]:.3g} at {np.round(points[j], 4).tolist()})",
                    "move the obstacle or change the initial stem")


#: The time-stepping schemes of the regular operator (41), by name (:mod:`stemsolver.regular.schemes`).
SCHEMES = ("rotation", "euler", "midpoint", "strang")
#: The scheme name that lets a run with a tolerance choose the cheapest scheme (:mod:`stemsolver.run.ladder`).
AUTO = "auto"
#: Limits of SolverOptions.validate (lifted by ``force``): steps per run, and the solver state
#: estimated at BYTES_PER_NODE per node (the arrays per segment and the push-out's working copies).
MAX_STEPS = 1_000_000
BYTES_PER_NODE = 2048
MAX_STATE_BYTES = 2e9
#: The exponent of the largest double: e^{beta (t - sigma)} of (E33) overflows past it.
MAX_EXPONENT = math.log(np.finfo(float).max)
#: The largest rotation one regular step (41) may give a tangent, and the fractions of the
#: smallest obstacle size and of delta0 a segment may span.
MAX_STEP_ROTATION = 1.0
OBSTACLE_FRACTION = 0.5
DELTA0_FRACTION = 2.0
MIN_STEPS = 10


@dataclass(frozen=True)
class SolverOptions:
    """Discretisation and push-out controls.

    ds: arc-length step [length]; dt: time step, None: dt = ds, as in the paper [time];
    T: final time [time]; scheme: the regular step (41): rotation, euler, midpoint or strang
    (:mod:`stemsolver.regular.schemes`);
    pushout_tol: the push-out stops when the penetration depth E (Ego) of the
    grown part is <= pushout_tol * ds**2 [-]; pushout_max_iter: cap on
    linearise-solve-rotate rounds [rounds]; contact_margin: nodes with Phi below
    contact_margin * ds are candidate constraints [-]; breakdown_rate: a push-out
    round that needs a rotation larger than breakdown_rate * E (E the
    penetration depth (Ego) it removes) anywhere means no small push-out exists,
    breakdown (B): the constant of (omes), (ol2) has blown up [rad/length];
    force: run even past the size limits of :meth:`size` (MAX_STEPS, MAX_STATE_BYTES);
    tolerance: None: one run at ds, dt; a number: the ladder of :mod:`stemsolver.run.ladder` finds ds and dt
    (ds and dt given are then ignored) so that the estimated error of the final curve is <= tolerance, and
    ``scheme`` may be ``auto``: the cheapest for the tolerance, from the accuracy study's costs [length];
    error_estimate: the pipeline also runs a companion at 2 ds (and 2 dt) and reports the
    Richardson estimate of the error of the final curve and tip (:mod:`pipeline.run.estimate`),
    the solver itself ignores it;
    extrapolate: the same companion, and the pipeline also writes the Richardson extrapolation
    of the final curve, P + (P - P_2ds) / (2^p - 1) (2 P - P_2ds with contact), p the order of
    the estimate; the solver itself ignores it;
    keep_every: Simulation.run keeps the record (the curve, chi, mu, omega) of every keep_every-th
    step and of the last, and the metrics of every step (Run.frame()); a stream of the records
    (Simulation.steps(), the pipeline) gets every step [steps].
    """

    ds: float = 0.01
    T: float = 4.0
    dt: float | None = None
    scheme: str = "midpoint"
    pushout_tol: float = 1e-3
    pushout_max_iter: int = 100
    contact_margin: float = 1.0
    breakdown_rate: float = 1000.0
    force: bool = False
    error_estimate: bool = False
    extrapolate: bool = False
    keep_every: int = 1
    tolerance: float | None = None

    @property
    def step(self) -> float:
        return self.ds if self.dt is None else self.dt

    def size(self, t0: float) -> tuple[int, int, float]:
        """Estimated steps, nodes at T and bytes of solver state of a run from t0 (checked by validate)."""
        steps = math.ceil((self.T - t0) / self.step - 1e-9)
        nodes = math.ceil(self.T / self.ds) + 1
        return steps, nodes, nodes * BYTES_PER_NODE

    def validate(self, t0: float, prefix: str = "solver") -> None:
        require_positive(f"{prefix}.ds", self.ds)
        require_positive(f"{prefix}.T", self.T)
        if self.dt is not None:
            require_positive(f"{prefix}.dt", self.dt)
            if self.dt > self.ds * (1 + 1e-12):
                raise ConfigError(f"{prefix}.dt", f"{self.dt} > ds = {self.ds}",
                                  "the tip may grow at most one segment per step: set dt <= ds")
        if not self.T > t0:
            raise ConfigError(f"{prefix}.T", f"{self.T} <= t0 = {t0:.6g} (the initial stem's length)",
                              "give a final time beyond the initial length")
        if self.tolerance is not None and not (isinstance(self.tolerance, (int, float))
                                                 and math.isfinite(self.tolerance) and self.tolerance > 0):
            raise ConfigError(f"{prefix}.tolerance", f"{self.tolerance!r} must be a number > 0",
                              "give the error of the final curve to reach, e.g. 1e-3, or null for one run")
        if self.scheme == AUTO and self.tolerance is None:
            raise ConfigError(f"{prefix}.scheme", f"{AUTO} chooses by the tolerance, and none is given",
                              f"give {prefix}.tolerance, or one of {', '.join(SCHEMES)}")
        if self.scheme not in (*SCHEMES, AUTO):
            raise ConfigError(f"{prefix}.scheme", f"unknown scheme {self.scheme!r}",
                              f"choose one of {', '.join(SCHEMES)}, or {AUTO} with a tolerance")
        require_positive(f"{prefix}.pushout_tol", self.pushout_tol)
        if self.pushout_max_iter < 1:
            raise ConfigError(f"{prefix}.pushout_max_iter", f"{self.pushout_max_iter} < 1", "allow at least one round")
        require_positive(f"{prefix}.contact_margin", self.contact_margin)
        require_positive(f"{prefix}.breakdown_rate", self.breakdown_rate)
        if self.keep_every < 1:
            raise ConfigError(f"{prefix}.keep_every", f"{self.keep_every} < 1", "keep at least every step's record (keep_every >= 1)")
        steps, nodes, state = self.size(t0)
        if not self.force and state > MAX_STATE_BYTES:
            raise ConfigError(f"{prefix}.ds", f"{self.ds:g} makes {nodes:.3g} nodes, about {state / 1e9:.3g} GB of "
                              f"solver state (limit {MAX_STATE_BYTES / 1e9:g} GB)",
                              f"give a coarser ds, or {prefix}.force=true to run anyway")
        if not self.force and steps > MAX_STEPS:
            raise ConfigError(f"{prefix}.dt" if self.dt is not None else f"{prefix}.ds",
                              f"{self.step:g} makes {steps:.3g} steps (limit {MAX_STEPS:.0e}; the metrics tables "
                              f"alone would take about {steps * 600 / 1e9:.3g} GB)",
                              f"give a larger step, or {prefix}.force=true to run anyway")


def active_effects(scene: Scene, model: Model) -> frozenset[str]:
    """The effects this run evaluates: only those the scene and model call for."""
    on = set()
    if model.kappa != 0:
        on.add("gravity")
    if model.clinging is not None and model.clinging.gamma > 0 and scene.obstacles:
        on.add("clinging")
    if math.isfinite(model.alpha):
        on.add("elongation")
    if scene.obstacles:
        on.add("contact")
    return frozenset(on)


def check_resolution(scene: Scene, model: Model, options: SolverOptions) -> None:
    """Refuse a grid too coarse for the scene, and constants that overflow, before the first step.

    - ds <= OBSTACLE_FRACTION * the smallest obstacle size (:meth:`Obstacle.size`: radius, half side): the
      polygon must follow the boundary it is pushed out of (pig);
    - ds <= DELTA0_FRACTION * delta0 for a vine: clinging acts within delta0 (Section 7);
    - at least MIN_STEPS steps from t0 to T;
    - beta T <= MAX_EXPONENT: the weights e^{beta (t - sigma)} of (E33) stay finite;
    - one regular step (41) turns a tangent by at most dt (kappa + gamma) min(T, 1/beta)
      (|Psi| <= (kappa + gamma) e^{-beta (t - sigma)}, (PSD2)); that must be <= MAX_STEP_ROTATION.
    """
    t0 = scene.stem.birth_time(model.alpha)
    limits = [(OBSTACLE_FRACTION * o.size(), f"{OBSTACLE_FRACTION:g} x the size of scene.obstacles[{i}]")
              for i, o in enumerate(scene.obstacles)]
    if model.clinging is not None and scene.obstacles:
        limits.append((DELTA0_FRACTION * model.clinging.delta0, f"{DELTA0_FRACTION:g} x model.delta0"))
    limits.append(((options.T - t0) / MIN_STEPS, f"(T - t0) / {MIN_STEPS}"))
    limit, why = min(limits)
    if options.ds > limit:
        raise ConfigError("solver.ds", f"{options.ds:g} is coarser than {why} = {limit:.3g}",
                          f"give solver.ds <= {limit:.3g}")
    if model.beta * options.T > MAX_EXPONENT:
        raise ConfigError("model.beta", f"beta T = {model.beta * options.T:.3g} > {MAX_EXPONENT:.1f}: the weights "
                          "e^{beta (t - s)} of (E33) overflow a double", f"give model.beta <= {MAX_EXPONENT / options.T:.3g}")
    gamma = model.clinging.gamma if model.clinging is not None else 0.0
    memory = options.T if model.beta == 0 else min(options.T, 1 / model.beta)
    turn = options.step * (abs(model.kappa) + gamma) * memory
    if turn > MAX_STEP_ROTATION:
        raise ConfigError("model.kappa" if abs(model.kappa) >= gamma else "model.gamma",
                          f"one step of dt = {options.step:g} may turn the stem by {turn:.3g} rad "
                          f"(dt (|kappa| + gamma) min(T, 1/beta), limit {MAX_STEP_ROTATION:g})",
                          "give a smaller kappa or gamma, or a smaller solver.dt")
