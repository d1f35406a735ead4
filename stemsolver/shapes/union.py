"""A union of shapes."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError
from .base import Obstacle


@dataclass(frozen=True)
class Union(Obstacle):
    """The union of several shapes: Phi = min_i Phi_i (exact outside).  Built in code, not in the config."""

    parts: tuple[Obstacle, ...]
    name = "union"
    configurable = False

    @property
    def dim(self) -> int:
        return self.parts[0].dim

    def validate(self, prefix):
        if not self.parts:
            raise ConfigError(f"{prefix}.parts", "is empty", "give at least one shape")
        for i, p in enumerate(self.parts):
            p.validate(f"{prefix}.parts[{i}]")
            if p.dim != self.parts[0].dim:
                raise ConfigError(f"{prefix}.parts[{i}]", "has a different dimension", "use shapes of one dimension")

    def primitives(self):
        return [p for part in self.parts for p in part.primitives()]

    def bounds(self):
        los, his = zip(*(p.bounds() for p in self.parts))
        return np.min(los, axis=0), np.max(his, axis=0)

    def size(self):
        """The smallest size of the parts."""
        return min((p.size() for p in self.parts), default=np.inf)

    def drawing(self, extent, color):
        """Each part's drawing, at the subpath of its index."""
        return [(f"/{j}{path}", archetype, fields) for j, part in enumerate(self.parts)
                for path, archetype, fields in part.drawing(extent, color)]
