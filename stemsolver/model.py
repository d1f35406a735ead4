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
from dataclasses import dataclass, field

import numpy as np

from .errors import ConfigError, require_finite, require_positive
from .initial import CurveStem, StraightStem
from .obstacles import Obstacle
from .schemes import SCHEME_CLASSES

EFFECTS = ("gravity", "clinging", "elongation", "contact")
BOUNDARY_TOL = 1e-12  # an initial stem this deep in an obstacle touches it: rounding of a boundary point


@dataclass(frozen=True)
class Clinging:
    """The clinging potential psi(x) = eta(d(x, Omega)) with the eta of Section 7:

    eta(d) = gamma (1 - e^{-d}) for 0 <= d < delta0, and gamma (1 - e^{-delta0})
    for d >= delta0, so grad psi = gamma e^{-d} n below delta0 and 0 above.
    """

    gamma: float
    delta0: float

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

    beta: stiffness exponent, older cells bend as e^{-beta (t - sigma)};
    kappa: strength of the response to gravity (F1);
    clinging: the vine's response (F2), None for a tree stem;
    alpha: elongation rate of (dL), (PP); inf means d ell = d sigma;
    c1, c2: twist and bend weights of the push-out energy (E33)/(E35).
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
            self.clinging.validate(f"{prefix}.clinging")


@dataclass(frozen=True)
class Scene:
    """Obstacles and the initial stem P(t0, .), grown during [0, t0], t0 = its length."""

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
            phi = obstacle.sdist(samples)[0]
            if phi.min() < -BOUNDARY_TOL:
                j = int(np.argmin(phi))
                raise ConfigError(
                    where, f"the initial stem enters it (depth {-phi[j]:.3g} at {np.round(samples[j], 4).tolist()})",
                    "move the obstacle or change the initial stem")


SCHEMES = tuple(SCHEME_CLASSES)


@dataclass(frozen=True)
class SolverOptions:
    """Discretisation and push-out controls.

    ds: arc-length step; dt: time step (None means dt = ds, as in the paper);
    T: final time; scheme: see :mod:`stemsolver.schemes`;
    pushout_tol: the push-out stops when the penetration depth E (Ego) of the
    grown part is <= pushout_tol * ds**2; pushout_max_iter: cap on
    linearise-solve-rotate rounds; contact_margin: nodes with Phi below
    contact_margin * ds are candidate constraints; breakdown_rate: a push-out
    round that needs a rotation larger than breakdown_rate * E (rad, E the
    penetration depth (Ego) it removes) anywhere means no small push-out exists,
    breakdown (B): the constant of (omes), (ol2) has blown up;
    always_compute: effects evaluated even where the scene and model make them
    vanish (tests use it to compare against the skipped computation).
    """

    ds: float = 0.01
    T: float = 4.0
    dt: float | None = None
    scheme: str = "midpoint"
    pushout_tol: float = 1e-3
    pushout_max_iter: int = 100
    contact_margin: float = 1.0
    breakdown_rate: float = 1000.0
    always_compute: frozenset[str] = field(default_factory=frozenset)

    @property
    def step(self) -> float:
        return self.ds if self.dt is None else self.dt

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
        if self.scheme not in SCHEMES:
            raise ConfigError(f"{prefix}.scheme", f"unknown scheme {self.scheme!r}", f"choose one of {', '.join(SCHEMES)}")
        require_positive(f"{prefix}.pushout_tol", self.pushout_tol)
        if self.pushout_max_iter < 1:
            raise ConfigError(f"{prefix}.pushout_max_iter", f"{self.pushout_max_iter} < 1", "allow at least one round")
        require_positive(f"{prefix}.contact_margin", self.contact_margin)
        require_positive(f"{prefix}.breakdown_rate", self.breakdown_rate)
        unknown = set(self.always_compute) - set(EFFECTS)
        if unknown:
            raise ConfigError(f"{prefix}.always_compute", f"unknown effects {sorted(unknown)}", f"choose from {EFFECTS}")


def active_effects(scene: Scene, model: Model, options: SolverOptions) -> frozenset[str]:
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
    return frozenset(on | set(options.always_compute))
