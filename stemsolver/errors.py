"""Errors raised by the solver.

Every validation problem is a :class:`ConfigError` whose message is one line
that names the offending field by its dotted path (``scene.obstacles[0].radius``)
and says how to fix it.
"""


class ConfigError(ValueError):
    """Invalid input: a one-line message naming the field and the fix."""

    def __init__(self, field: str, problem: str, fix: str):
        self.field = field
        super().__init__(f"{field}: {problem}; {fix}")


def require_finite(field: str, value) -> None:
    """Raise :class:`ConfigError` unless every entry of ``value`` is finite."""
    import numpy as np

    arr = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise ConfigError(field, f"{value!r} is not finite", "give a finite number")


def require_positive(field: str, value: float) -> None:
    """Raise :class:`ConfigError` unless ``value`` is a finite number > 0."""
    require_finite(field, value)
    if not value > 0:
        raise ConfigError(field, f"{value!r} must be > 0", "give a positive value")
