"""The polygon obstacle against computations of its own.

Phi (sdist) against brute force: the distance to each edge, the sign from a
crossing-number point-in-polygon test; the normal against the unit vector from
the brute-force nearest boundary point; the concave and convex corners, points
on the edges and at the vertices; the broad phase's bound against the minimum
of Phi sampled over boxes; the queries of DistanceField; the validation of a
bad polygon, in code and from a config, as one line that names the field and
the fix; and the step_wall experiment runs past the step.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from pipeline.config.build import build
from stemsolver import ConfigError, Disc, Model, Scene, SolverOptions, Status, StraightStem, Union, simulate
from stemsolver.shapes import SHAPES, ShapeArrays, lower_bounds
from stemsolver.shapes.field import DistanceField
from stemsolver.shapes.polygon import Polygon

L_SHAPE = ((0.0, 0.0), (2.0, 0.0), (2.0, 1.0), (1.0, 1.0), (1.0, 2.0), (0.0, 2.0))  # concave corner (1, 1)
STEP = ((0.3, -0.2), (1.5, -0.2), (1.5, 3.0), (0.6, 3.0), (0.6, 0.9), (0.3, 0.9))  # conf/experiment/step_wall


def star(n: int = 7, seed: int = 3) -> tuple[tuple[float, float], ...]:
    """A star-shaped polygon with n spikes: 2n corners, n of them concave, at random radii."""
    rng = np.random.default_rng(seed)
    angles = np.linspace(0, 2 * np.pi, 2 * n, endpoint=False) + rng.uniform(-0.1, 0.1, 2 * n)
    radii = np.where(np.arange(2 * n) % 2 == 0, rng.uniform(0.8, 1.2, 2 * n), rng.uniform(0.3, 0.5, 2 * n))
    return tuple((0.5 + r * math.cos(a), 1.0 + r * math.sin(a)) for r, a in zip(radii, angles))


POLYGONS = {
    "L": Polygon(L_SHAPE),
    "L clockwise": Polygon(L_SHAPE[::-1]),
    "step": Polygon(STEP),
    "star": Polygon(star()),
    "triangle": Polygon(((0.0, 0.0), (1.0, 0.2), (0.3, 0.9))),
}


def edge_nearest(x: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The point of the segment [a, b] nearest to each x (projection clipped to the segment)."""
    u = b - a
    t = np.clip((x - a) @ u / (u @ u), 0.0, 1.0)
    return a + t[:, None] * u


def inside(x: np.ndarray, vertices) -> np.ndarray:
    """Crossing number: a ray from x towards +x crosses the boundary an odd number of times."""
    v = np.asarray(vertices, dtype=float)
    odd = np.zeros(len(x), dtype=bool)
    for a, b in zip(v, np.roll(v, -1, axis=0)):
        straddles = (a[1] > x[:, 1]) != (b[1] > x[:, 1])
        with np.errstate(divide="ignore", invalid="ignore"):
            cross_x = a[0] + (x[:, 1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1])
        odd ^= straddles & (x[:, 0] < cross_x)
    return odd


def brute_force(polygon: Polygon, x: np.ndarray):
    """(Phi, n, gap): the signed distance (the least distance to an edge, negative inside), the unit
    vector from the nearest boundary point (outward), and how much farther the nearest point of any
    other part of the boundary is (small gap: x is near the medial axis, where n jumps)."""
    v = np.asarray(polygon.vertices, dtype=float)
    nearest = np.stack([edge_nearest(x, a, b) for a, b in zip(v, np.roll(v, -1, axis=0))])  # (edges, m, 2)
    dist = np.linalg.norm(x - nearest, axis=2)
    order = np.argsort(dist, axis=0)
    m = np.arange(len(x))
    best = nearest[order[0], m]
    sign = np.where(inside(x, v), -1.0, 1.0)
    r = dist[order[0], m]
    normal = sign[:, None] * (x - best) / r[:, None]
    other = np.linalg.norm(nearest[order[1:], m] - best, axis=2) > 1e-9  # another nearest point, not the same vertex
    gap = np.where(other, dist[order[1:], m] - r, np.inf).min(axis=0)
    return sign * r, normal, gap


def samples(polygon: Polygon, count: int = 4000, seed: int = 0) -> np.ndarray:
    lo, hi = polygon.bounds()
    return np.random.default_rng(seed).uniform(lo - 0.5, hi + 0.5, size=(count, 2))


@pytest.mark.parametrize("name", list(POLYGONS))
def test_phi_is_the_distance_to_the_nearest_edge_signed_by_a_point_in_polygon_test(name):
    polygon = POLYGONS[name]
    x = samples(polygon)
    phi, _ = polygon.sdist(x)
    expected, _, _ = brute_force(polygon, x)
    away = np.abs(expected) > 1e-9  # the crossing test is not asked about points on the boundary
    np.testing.assert_allclose(phi[away], expected[away], atol=1e-12)
    assert (phi < 0).sum() > 100 and (phi > 0).sum() > 100  # both sides were sampled


@pytest.mark.parametrize("name", list(POLYGONS))
def test_the_normal_is_the_unit_vector_from_the_nearest_boundary_point(name):
    polygon = POLYGONS[name]
    x = samples(polygon, seed=1)
    _, normal = polygon.sdist(x)
    expected, n, gap = brute_force(polygon, x)
    clear = (np.abs(expected) > 1e-9) & (gap > 1e-6)  # off the boundary and off the medial axis
    assert clear.mean() > 0.95
    np.testing.assert_allclose(normal[clear], n[clear], atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(normal, axis=1), 1.0, atol=1e-12)


@pytest.mark.parametrize("name", ["L", "L clockwise"])
def test_at_the_concave_corner(name):
    """Inside, the points whose nearest boundary point is the corner (1, 1) are at -|x - c| with n
    towards the corner; outside, in the notch, Phi is the distance to the nearer face."""
    polygon, c = POLYGONS[name], np.array([1.0, 1.0])
    theta = np.linspace(0.01, np.pi / 2 - 0.01, 50)
    toward = np.column_stack((np.cos(theta), np.sin(theta)))
    x = c - 0.3 * toward  # inside, in the cone of the inward normals at the corner
    phi, normal = polygon.sdist(x)
    np.testing.assert_allclose(phi, -0.3, atol=1e-12)
    np.testing.assert_allclose(normal, toward, atol=1e-12)
    notch = c + np.array([[0.2, 0.5], [0.5, 0.2], [0.1, 0.1 + 1e-3]])
    phi, normal = polygon.sdist(notch)
    np.testing.assert_allclose(phi, [0.2, 0.2, 0.1], atol=1e-12)
    np.testing.assert_allclose(normal, [[1.0, 0.0], [0.0, 1.0], [1.0, 0.0]], atol=1e-12)


def test_at_a_convex_corner_outside_phi_is_the_distance_to_the_corner():
    polygon, c = POLYGONS["L"], np.array([2.0, 0.0])
    theta = np.linspace(-np.pi / 2 + 0.01, -0.01, 30)
    away = np.column_stack((np.cos(theta), np.sin(theta)))
    phi, normal = polygon.sdist(c + 0.4 * away)
    np.testing.assert_allclose(phi, 0.4, atol=1e-12)
    np.testing.assert_allclose(normal, away, atol=1e-12)


def test_on_an_edge_phi_is_zero_and_n_the_edge_s_outer_normal():
    polygon = POLYGONS["L"]
    x = np.array([[0.5, 0.0], [2.0, 0.25], [1.5, 1.0], [1.0, 1.75], [0.0, 0.5], [0.75, 2.0]])
    phi, normal = polygon.sdist(x)
    np.testing.assert_array_equal(phi, 0.0)
    np.testing.assert_array_equal(normal, [[0, -1], [1, 0], [0, 1], [1, 0], [-1, 0], [0, 1]])


@pytest.mark.parametrize("name", ["L", "L clockwise", "step", "star"])
def test_at_a_vertex_phi_is_zero_and_n_the_outer_normal_of_an_edge_there(name):
    polygon = POLYGONS[name]
    v = polygon.counter_clockwise()
    phi, normal = polygon.sdist(v)
    np.testing.assert_array_equal(phi, 0.0)
    for i, n in enumerate(normal):
        edges = (v[i] - v[i - 1], v[(i + 1) % len(v)] - v[i])
        assert any(np.allclose(n, np.array([e[1], -e[0]]) / np.linalg.norm(e), atol=1e-15) for e in edges)


@pytest.mark.parametrize("name", list(POLYGONS))
def test_the_broad_phase_bound_is_a_lower_bound_of_phi_over_a_box(name):
    """Below max(min Phi, 0) over every box (Phi < 0 inside, where the bound is 0 or less), and
    positive for the boxes far from the polygon."""
    polygon = POLYGONS[name]
    arrays = ShapeArrays.of((polygon,))
    rng = np.random.default_rng(2)
    lo_s, hi_s = polygon.bounds()
    positive = 0
    for _ in range(80):
        a, b = rng.uniform(lo_s - 1.0, hi_s + 1.0, size=(2, 2))
        lo, hi = np.minimum(a, b), np.maximum(a, b)
        corners = np.array(np.meshgrid(*zip(lo, hi))).reshape(2, -1).T
        sample = np.vstack((rng.uniform(lo, hi, size=(400, 2)), corners))
        bound = lower_bounds(lo[None], hi[None], arrays.offsets, arrays.kinds, arrays.params)[0, 0]
        assert bound <= max(polygon.sdist(sample)[0].min(), 0.0) + 1e-12
        positive += bound > 0.05
    assert positive >= 5


def test_distance_field_queries_match_brute_force_with_a_disc_and_a_union():
    step = POLYGONS["step"]
    obstacles = (step, Disc((-0.5, 1.5), 0.2), Union((Polygon(L_SHAPE), Disc((3.0, 3.0), 0.5))))
    field = DistanceField(obstacles)
    x = np.column_stack((np.linspace(-0.8, 3.5, 500), np.linspace(-0.3, 3.4, 500)))
    each = np.array([o.sdist(x)[0] for o in obstacles])
    union_parts = np.minimum(brute_force(Polygon(L_SHAPE), x)[0], np.linalg.norm(x - (3.0, 3.0), axis=1) - 0.5)
    np.testing.assert_allclose(each[2], union_parts, atol=1e-12)  # a union: min over its parts
    margin = 0.15
    phi, _ = field.query(x, margin)
    near = each.min(axis=0) < margin
    np.testing.assert_allclose(phi[near], each.min(axis=0)[near], atol=1e-12)
    j, i, phi_pairs, _ = field.near(x, margin)
    np.testing.assert_array_equal(np.column_stack((j, i)), np.argwhere(each.T < margin))
    np.testing.assert_allclose(phi_pairs, each[i, j], atol=1e-12)


def test_size_bounds_centre_and_drawing():
    step = POLYGONS["step"]
    assert step.size() == pytest.approx(0.15)  # half the shortest edge, the tread of 0.3
    lo, hi = step.bounds()
    np.testing.assert_array_equal(lo, [0.3, -0.2])
    np.testing.assert_array_equal(hi, [1.5, 3.0])
    square = Polygon(((0.0, 0.0), (2.0, 0.0), (2.0, 2.0), (0.0, 2.0)))
    np.testing.assert_allclose(square.winding_center(), [1.0, 1.0])
    np.testing.assert_allclose(Polygon(L_SHAPE).winding_center(), [5 / 6, 5 / 6])
    triangle = Polygon(((1.0, 1.0), (4.0, 2.0), (2.0, 5.0)))  # off the origin: the centroid is the corners' mean
    np.testing.assert_allclose(triangle.winding_center(), [7 / 3, 8 / 3])
    [(path, archetype, fields)] = step.drawing(1.0, (1, 2, 3))
    assert (path, archetype, fields["colors"]) == ("", "LineStrips2D", (1, 2, 3))
    strip = fields["strips"][0]
    np.testing.assert_array_equal(strip[0], strip[-1])  # closed
    np.testing.assert_array_equal(step.sdist(strip)[0], 0.0)
    assert SHAPES["polygon"] is Polygon


PREFIX = "scene.obstacles[0]"

#: case: (vertices, field after the prefix, the problem (after the value it names), the fix)
BAD = {
    "too few vertices": (((0.0, 0.0), (1.0, 0.0)), ".vertices", "has 2 vertices",
                         "give at least 3 corners of a closed polygon"),
    "wrong dimension": (((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)), ".vertices[0]", "has 3 coordinates",
                        "give each corner as [x, y]: a polygon is planar"),
    "non-finite": (((0.0, 0.0), (1.0, math.nan), (0.0, 1.0)), ".vertices[1]", "is not finite", "give a finite number"),
    "repeated vertex": (((0.0, 0.0), (1.0, 0.0), (1.0, 0.0), (0.0, 1.0)), ".vertices[2]", "repeats vertices[1]",
                        "give each corner once"),
    "self-intersecting": (((0.0, 0.0), (1.0, 1.0), (1.0, 0.0), (0.0, 1.0)), ".vertices",
                          "is not a simple polygon: edges 0 and 2 meet",
                          "give the corners in order around the polygon, with no edges crossing"),
    "edges touching": (((0.0, 0.0), (2.0, 0.0), (2.0, 2.0), (1.0, 0.0), (0.0, 2.0)), ".vertices",
                       "is not a simple polygon: edges 0 and 2 meet",
                       "give the corners in order around the polygon, with no edges crossing"),
    "folding back": (((0.0, 0.0), (2.0, 0.0), (1.0, 0.0), (1.0, 1.0)), ".vertices",
                     "is not a simple polygon: edges 0 and 1 meet",
                     "give the corners in order around the polygon, with no edges crossing"),
    "folding back a little": (((0.0, 0.0), (2.0, 0.0), (1.6, 0.0), (1.0, 1.0)), ".vertices",
                              "is not a simple polygon: edges 0 and 1 meet",
                              "give the corners in order around the polygon, with no edges crossing"),
}


@pytest.mark.parametrize("case", list(BAD))
def test_a_bad_polygon_is_refused_naming_the_field_the_problem_and_the_fix(case):
    vertices, field, problem, fix = BAD[case]
    with pytest.raises(ConfigError) as error:
        Polygon(vertices).validate(PREFIX)
    assert error.value.field == PREFIX + field
    message = str(error.value)
    assert message.startswith(f"{PREFIX}{field}: ") and "\n" not in message
    said, _, how = message[len(PREFIX + field) + 2:].partition("; ")
    assert said.endswith(problem) and how == fix


@pytest.mark.parametrize("name", list(POLYGONS))
def test_a_valid_polygon_passes(name):
    assert POLYGONS[name].validate(PREFIX) is None


@pytest.mark.parametrize("vertices, field", [
    ("[[0.3,-0.2],[1.5,-0.2]]", "scene.obstacles[0].vertices"),
    ("[[0.3,-0.2],[1.5,-0.2,0.0],[1.5,3.0]]", "scene.obstacles[0].vertices[1]"),
    ("[[0.3,-0.2],[1.5,3.0],[1.5,-0.2],[0.3,3.0]]", "scene.obstacles[0].vertices"),
])
def test_a_bad_polygon_in_a_config_is_refused_by_the_build(vertices, field, compose_experiment, tmp_path):
    cfg = compose_experiment(["+experiment=step_wall", f"scene.obstacles.0.vertices={vertices}"], tmp_path)
    with pytest.raises(ConfigError) as error:
        build(cfg)
    assert error.value.field == field and "\n" not in str(error.value)


def test_a_polygon_takes_vertices_and_no_other_field(compose_experiment, tmp_path):
    cfg = compose_experiment(["+experiment=step_wall", "scene.obstacles.0.radius=0.5"], tmp_path)
    with pytest.raises(ConfigError) as error:
        build(cfg)
    assert str(error.value) == "scene.obstacles[0].radius: is not a field of a polygon; a polygon takes vertices"


def test_the_step_wall_experiment_builds_the_step_and_the_stem_grows_past_it(compose_experiment, tmp_path):
    scene, model, options = build(compose_experiment(["+experiment=step_wall"], tmp_path))
    assert scene.obstacles == (Polygon(STEP),)
    run = simulate(scene, model, SolverOptions(ds=0.02, T=2.5))
    assert run.summary.status == Status.COMPLETED
    final = run.records[-1].P
    phi = scene.obstacles[0].sdist(final)[0]
    assert phi.min() > -0.02 ** 2  # outside, to the push-out's tolerance
    assert np.linalg.norm(final - (0.3, 0.9), axis=1).min() < 0.02  # it leans on the step's edge
    assert final[-1, 1] > 2.0 and phi[-1] < 0.02  # its tip on the upper face, far past the step


def test_a_polygon_scene_runs_in_code():
    scene = Scene(StraightStem(0.1, (0.5, 0.8660254037844386)), (Polygon(STEP),))
    run = simulate(scene, Model(kappa=0.0), SolverOptions(ds=0.02, T=1.5))
    assert run.summary.status == Status.COMPLETED
    assert run.summary.counters["distance_evaluations"] > 0


def meet_by_parameters(p, q, r, s) -> bool:
    """Whether the closed segments [p, q] and [r, s] meet, in exact rational arithmetic: the parameters t, u
    of p + t (q - p) = r + u (s - r) both in [0, 1]; for parallel segments, whether they lie on one line and
    their projections on it overlap (a segment of one point is the pair of its point)."""
    from fractions import Fraction

    p, q, r, s = ([Fraction(c) for c in point] for point in (p, q, r, s))
    e, f, g = [q[0] - p[0], q[1] - p[1]], [s[0] - r[0], s[1] - r[1]], [r[0] - p[0], r[1] - p[1]]
    det = e[0] * f[1] - e[1] * f[0]
    if det != 0:
        t, u = (g[0] * f[1] - g[1] * f[0]) / det, (g[0] * e[1] - g[1] * e[0]) / det
        return 0 <= t <= 1 and 0 <= u <= 1
    if e[0] * g[1] - e[1] * g[0] != 0 or f[0] * g[1] - f[1] * g[0] != 0:
        return False  # parallel on two lines (a point segment off the other's line)
    axis = 0 if max(p[0], q[0], r[0], s[0]) != min(p[0], q[0], r[0], s[0]) else 1
    return max(min(p[axis], q[axis]), min(r[axis], s[axis])) <= min(max(p[axis], q[axis]), max(r[axis], s[axis]))


def test_segments_meet_as_their_parameters_say_on_every_degenerate_case():
    """``segments_meet`` (the orientation tests the polygon's validation uses) against the parameters of the
    two lines in exact arithmetic, on 4000 random pairs of segments with corners on a 5 x 5 grid: crossing,
    touching at an end or inside, collinear overlapping or apart, parallel, and segments of one point."""
    from stemsolver.shapes.polygon import segments_meet

    rng = np.random.default_rng(8)
    cases = rng.integers(0, 5, size=(4000, 4, 2)).astype(float)
    got = [segments_meet(*case) for case in cases]
    expected = [meet_by_parameters(*case) for case in cases]
    assert got == expected
    assert 0.2 < np.mean(expected) < 0.8


@pytest.mark.parametrize("turn", [1, -1], ids=["counter-clockwise", "clockwise"])
def test_the_corners_are_taken_counter_clockwise_whichever_way_round_they_are_given(turn):
    """``counter_clockwise``: the corners as given or reversed, whichever has a positive signed area (the
    shoelace formula), on star-shaped random polygons about a point off the origin."""
    rng = np.random.default_rng(4)
    for _ in range(20):
        angle, radius = np.sort(rng.uniform(0.0, 2 * np.pi, 7))[::turn], rng.uniform(0.5, 2.0, 7)
        corners = np.column_stack((3.0 + radius * np.cos(angle), -1.0 + radius * np.sin(angle)))
        ordered = Polygon(tuple(map(tuple, corners))).counter_clockwise()
        following = np.roll(ordered, -1, axis=0)
        assert np.sum(ordered[:, 0] * following[:, 1] - following[:, 0] * ordered[:, 1]) > 0
        np.testing.assert_array_equal(ordered, corners if turn == 1 else corners[::-1])
