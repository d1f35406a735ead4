"""Every shape's validation: a bad parameter is refused with a one-line ConfigError
``field: problem; fix`` naming the field under the caller's prefix, and a valid shape passes."""
from __future__ import annotations

import math

import pytest

from stemsolver import Capsule, ConfigError, Disc, HalfPlane
from stemsolver import Box, Union

PREFIX = "scene.obstacles[2]"

#: shape: (field after the prefix, the problem (after the value it names), the fix)
BAD = {
    "disc centre": (Disc((math.nan, 0.0), 1.0), ".center", "is not finite", "give a finite number"),
    "disc radius": (Disc((0.0, 0.0), -1.0), ".radius", "must be > 0", "give a positive value"),
    "half-plane point": (HalfPlane((0.0, math.inf), (0.0, 1.0)), ".point", "is not finite", "give a finite number"),
    "half-plane normal": (HalfPlane((0.0, 0.0), (math.nan, 1.0)), ".normal", "is not finite", "give a finite number"),
    "half-plane dimensions": (HalfPlane((0.0, 0.0), (0.0, 0.0, 1.0)), ".normal",
                              "has a different dimension from point", "give both with the same length"),
    "half-plane zero normal": (HalfPlane((0.0, 0.0), (0.0, 0.0)), ".normal", "is the zero vector",
                               "give a nonzero outer normal"),
    "capsule a": (Capsule((math.nan, 0.0), (1.0, 0.0), 0.1), ".a", "is not finite", "give a finite number"),
    "capsule b": (Capsule((0.0, 0.0), (1.0, -math.inf), 0.1), ".b", "is not finite", "give a finite number"),
    "capsule radius": (Capsule((0.0, 0.0), (1.0, 0.0), 0.0), ".radius", "0.0 must be > 0", "give a positive value"),
    "capsule of no length": (Capsule((0.5, 1.0), (0.5, 1.0 + 1e-12), 0.1), ".b", "equals a",
                             "give a segment of positive length (or use a disc)"),
    "box centre": (Box((0.0, math.nan), (1.0, 1.0)), ".center", "is not finite", "give a finite number"),
    "box half size": (Box((0.0, 0.0), (1.0, 0.0)), ".half_size[1]", "0.0 must be > 0", "give a positive value"),
    "box dimensions": (Box((0.0, 0.0), (1.0, 1.0, 1.0)), ".half_size", "has a different dimension from center",
                       "give both with the same length"),
    "empty union": (Union(()), ".parts", "is empty", "give at least one shape"),
    "union part": (Union((Disc((0.0, 0.0), 1.0), Capsule((0.0, 0.0), (1.0, 0.0), -0.5))), ".parts[1].radius",
                   "-0.5 must be > 0", "give a positive value"),
    "union dimensions": (Union((Disc((0.0, 0.0), 1.0), Disc((0.0, 0.0, 0.0), 1.0))), ".parts[1]",
                         "has a different dimension", "use shapes of one dimension"),
}

GOOD = [Disc((0.0, 1.0), 0.5), HalfPlane((0.0, -0.1), (0.0, 2.0)), Capsule((0.0, 1.0), (1.0, 1.0), 0.1),
        Box((0.0, 1.0, 2.0), (0.5, 0.5, 0.1)), Union((Disc((0.0, 1.0), 0.5), Box((1.0, 1.0), (0.2, 0.3)))),
        Capsule((0.0, 0.0, 1.0), (0.0, 0.0, 1.1), 0.05)]


@pytest.mark.parametrize("case", list(BAD))
def test_a_bad_shape_is_refused_naming_the_field_the_problem_and_the_fix(case):
    shape, field, problem, fix = BAD[case]
    with pytest.raises(ConfigError) as error:
        shape.validate(PREFIX)
    assert error.value.field == PREFIX + field
    message = str(error.value)
    assert message.startswith(f"{PREFIX}{field}: ") and "\n" not in message
    said, _, how = message[len(PREFIX + field) + 2:].partition("; ")
    assert said.endswith(problem) and how == fix  # the problem after the value it names, the fix as a whole


@pytest.mark.parametrize("shape", GOOD, ids=lambda s: s.name)
def test_a_valid_shape_passes(shape):
    assert shape.validate(PREFIX) is None
