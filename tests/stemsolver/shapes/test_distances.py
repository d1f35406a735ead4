"""Signed distances, normals, bounds and the broad phase (stemsolver.shapes, stemsolver.shapes.field)
against computations of their own.

Phi of each shape against its distance computed another way (the projection onto a box by
clipping, a segment sampled densely); the normal n against the central-difference gradient of that
Phi; a bounding box against its defining property (it holds the shape and each face touches it);
the broad phase's bound against the minimum of Phi over the box; the queries of DistanceField
against brute force over every point and obstacle.
"""
from __future__ import annotations

import numpy as np
import pytest

from stemsolver import Capsule, Disc, HalfPlane
from stemsolver import Box, Union
from stemsolver.shapes import ShapeArrays, evaluate, lower_bounds
from stemsolver.shapes.field import BLOCK, DistanceField, block_bounds, bounded_pairs, pairs_below

def segment_distance(x: np.ndarray, a, b) -> np.ndarray:
    """Distance from each x to the segment [a, b]: to the line (area of the parallelogram over the
    base) where the foot of the perpendicular is on the segment, else to the nearer end."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    u, r = b - a, x - a
    if len(a) == 2:
        area = np.abs(u[0] * r[:, 1] - u[1] * r[:, 0])
    else:
        area = np.linalg.norm(np.cross(u, r), axis=1)
    along = r @ u
    ends = np.minimum(np.linalg.norm(r, axis=1), np.linalg.norm(x - b, axis=1))
    return np.where((along > 0) & (along < u @ u), area / np.linalg.norm(u), ends)


def box_phi(x: np.ndarray, center, half) -> np.ndarray:
    """Phi of a box: the distance to its projection (clipping) outside, minus the depth below the
    nearest face inside."""
    c, h = np.asarray(center, dtype=float), np.asarray(half, dtype=float)
    outside = np.linalg.norm(x - np.clip(x, c - h, c + h), axis=1)
    depth = (h - np.abs(x - c)).min(axis=1)
    return np.where(depth > 0, -depth, outside)


def expected_phi(shape, x: np.ndarray) -> np.ndarray:
    """Phi of ``shape`` at x, computed without the solver's kernels."""
    if isinstance(shape, Disc):
        return np.linalg.norm(x - np.asarray(shape.center), axis=1) - shape.radius
    if isinstance(shape, HalfPlane):
        n = np.asarray(shape.normal, dtype=float)
        return (x - np.asarray(shape.point)) @ (n / np.linalg.norm(n))
    if isinstance(shape, Capsule):
        return segment_distance(x, shape.a, shape.b) - shape.radius
    if isinstance(shape, Box):
        return box_phi(x, shape.center, shape.half_size)
    return np.min([expected_phi(part, x) for part in shape.parts], axis=0)


def gradient(shape, x: np.ndarray, h: float = 1e-5) -> np.ndarray:
    """grad Phi by central differences of :func:`expected_phi`."""
    columns = []
    for q in range(x.shape[1]):
        e = np.zeros(x.shape[1])
        e[q] = h
        columns.append((expected_phi(shape, x + e) - expected_phi(shape, x - e)) / (2 * h))
    return np.stack(columns, axis=1)


SHAPES = {
    "disc": Disc((0.4, 1.1), 0.35),
    "ball": Disc((0.4, -0.2, 1.1), 0.35),
    "ground": HalfPlane((0.0, -0.1), (0.3, 2.0)),
    "wall": HalfPlane((1.0, 0.5), (-0.5, 0.0)),  # a normal shorter than 1 is a direction too
    "ceiling": HalfPlane((0.0, 2.5), (0.2, -1.0)),
    "half-space": HalfPlane((0.2, 0.0, -0.1), (0.0, -1.0, 3.0)),
    "overhang": HalfPlane((0.0, 0.3, 2.5), (0.3, 0.2, -1.0)),  # a spatial ceiling: its normal points down
    "branch": Capsule((-0.3, 0.9), (0.8, 1.4), 0.15),
    "cylinder": Capsule((-0.3, 0.2, 0.9), (0.8, -0.1, 1.4), 0.15),
    "square": Box((0.5, 0.8), (0.3, 0.2)),
    "cube": Box((0.5, 0.1, 0.8), (0.3, 0.25, 0.2)),
    "union": Union((Disc((0.0, 1.0), 0.3), Box((0.6, 1.0), (0.2, 0.4)), Capsule((0.0, 2.0), (1.0, 2.2), 0.1))),
}
BOUNDED = [name for name, shape in SHAPES.items() if not isinstance(shape, HalfPlane)]


def points(shape, count: int = 60, seed: int = 0) -> np.ndarray:
    """Random points inside and around ``shape`` where Phi is smooth (none next to a kink)."""
    rng = np.random.default_rng(seed)
    lo, hi = shape.bounds()
    lo, hi = np.where(np.isfinite(lo), lo, -1.0), np.where(np.isfinite(hi), hi, 2.0)
    x = np.vstack((rng.uniform(lo, hi, size=(2 * count, shape.dim)),
                   rng.uniform(lo - 0.5, hi + 0.5, size=(2 * count, shape.dim))))
    # and as many within 0.1 of the boundary, on either side: x - (Phi(x) - delta) grad Phi
    near = x - (expected_phi(shape, x) - rng.uniform(-0.1, 0.1, size=len(x)))[:, None] * gradient(shape, x)
    x = rng.permutation(np.vstack((x, near)))
    # keep points where Phi is smooth: the central differences over two steps agree
    g, g1 = gradient(shape, x, 1e-5), gradient(shape, x, 1e-4)
    return x[np.linalg.norm(g - g1, axis=1) < 1e-5][:count]


@pytest.mark.parametrize("name", list(SHAPES))
def test_phi_is_the_signed_distance_and_n_its_gradient(name):
    shape = SHAPES[name]
    x = points(shape)
    assert len(x) >= 30
    phi, normal = shape.sdist(x)
    np.testing.assert_allclose(phi, expected_phi(shape, x), atol=1e-8)
    np.testing.assert_allclose(normal, gradient(shape, x), atol=1e-6)
    np.testing.assert_allclose(np.linalg.norm(normal, axis=1), 1.0, rtol=1e-12)
    assert (phi < 0).any() and (phi > 0).any()


def test_inside_a_box_n_is_the_normal_of_the_nearest_face():
    box = SHAPES["cube"]
    x = np.array([[0.5, 0.1, 0.95], [0.25, 0.12, 0.8], [0.5, -0.1, 0.81]])  # nearest faces: +z, -x, -y
    phi, normal = box.sdist(x)
    np.testing.assert_allclose(phi, [-0.05, -0.05, -0.05], atol=1e-12)
    np.testing.assert_array_equal(normal, [[0, 0, 1], [-1, 0, 0], [0, -1, 0]])


def test_on_a_face_of_a_box_phi_is_zero_and_n_the_face_normal():
    box = Box((0.5, 0.25, 0.75), (0.25, 0.125, 0.25))  # binary fractions: the points are on the faces exactly
    x = np.array([[0.75, 0.25, 0.75], [0.5, 0.125, 0.625], [0.375, 0.25, 1.0]])
    phi, normal = box.sdist(x)
    np.testing.assert_array_equal(phi, [0.0, 0.0, 0.0])
    np.testing.assert_array_equal(normal, [[1, 0, 0], [0, -1, 0], [0, 0, 1]])


def test_a_point_as_near_two_parts_of_a_union_takes_the_normal_of_the_first():
    x = np.array([[0.0, 0.3]])
    for first, second in ((-1.0, 1.0), (1.0, -1.0)):
        union = Union((Disc((first, 0.0), 0.5), Disc((second, 0.0), 0.5)))
        phi, normal = union.sdist(x)
        np.testing.assert_allclose(normal, Disc((first, 0.0), 0.5).sdist(x)[1], rtol=1e-15)


def test_without_obstacles_phi_is_infinite_and_no_obstacle_is_nearest():
    x = np.array([[0.0, 1.0], [2.0, 3.0]])
    phi, normal, which = ShapeArrays.of(()).sdist(x)
    assert np.all(np.isinf(phi)) and not normal.any() and which.tolist() == [-1, -1]


def test_the_nearest_obstacle_gives_phi_n_and_its_index():
    shapes = (SHAPES["disc"], SHAPES["branch"], SHAPES["square"])
    x = np.concatenate([points(s, 20, seed) for seed, s in enumerate(shapes)])
    each = np.array([expected_phi(s, x) for s in shapes])
    phi, normal, which = ShapeArrays.of(shapes).sdist(x)
    np.testing.assert_array_equal(which, each.argmin(axis=0))
    np.testing.assert_allclose(phi, each.min(axis=0), atol=1e-8)
    for o, shape in enumerate(shapes):
        np.testing.assert_allclose(normal[which == o], shape.sdist(x[which == o])[1], atol=1e-15)


@pytest.mark.parametrize("name", BOUNDED)
def test_the_bounding_box_holds_the_shape_and_each_face_touches_it(name):
    shape = SHAPES[name]
    lo, hi = shape.bounds()
    d = shape.dim
    for q in range(d):
        others = [np.linspace(lo[p], hi[p], 401 if d == 2 else 61) for p in range(d) if p != q]
        across = np.stack(np.meshgrid(*others), axis=-1).reshape(-1, d - 1)
        for side in (lo[q], hi[q]):
            phi = shape.sdist(np.insert(across, q, side, axis=1))[0]
            assert phi.min() >= -1e-12  # the shape is inside the box
            assert phi.min() <= 0.01  # and touches this face (up to the grid's spacing)


def test_a_half_plane_is_unbounded():
    for name in ("ground", "wall", "ceiling", "half-space", "overhang"):
        lo, hi = SHAPES[name].bounds()
        assert np.all(lo == -np.inf) and np.all(hi == np.inf)


def test_dimensions():
    assert [SHAPES[n].dim for n in ("disc", "ball", "ground", "wall", "ceiling", "half-space", "branch", "cylinder",
                                    "square", "cube", "union")] == [2, 3, 2, 2, 2, 3, 2, 3, 2, 3, 2]


def bounds_and_minima(shape, boxes: int = 40, seed: int = 1):
    """The broad phase's bound of each primitive over random boxes, and min Phi sampled in each box."""
    rng = np.random.default_rng(seed)
    arrays = ShapeArrays.of((shape,))
    out = []
    lo_s, hi_s = shape.bounds()
    lo_s, hi_s = np.where(np.isfinite(lo_s), lo_s, -1.0), np.where(np.isfinite(hi_s), hi_s, 2.0)
    for _ in range(boxes):
        a, b = rng.uniform(lo_s - 0.6, hi_s + 0.6, size=(2, shape.dim))
        lo, hi = np.minimum(a, b), np.maximum(a, b)
        inside = rng.uniform(lo, hi, size=(400, shape.dim))
        corners = np.array(np.meshgrid(*zip(lo, hi))).reshape(shape.dim, -1).T
        sample = np.vstack((inside, corners))
        bound = lower_bounds(lo[None], hi[None], arrays.offsets, arrays.kinds, arrays.params)[0, 0]
        out.append((lo, hi, bound, shape.sdist(sample)[0].min()))
    return out


@pytest.mark.parametrize("name", ["disc", "ball", "ground", "wall", "ceiling", "half-space", "overhang"])
def test_the_bound_of_a_disc_or_half_plane_is_the_minimum_of_phi_over_the_box(name):
    """For these the minimum over a box is at the projection of the centre (at a corner of the box
    for a half-plane), so the bound is exact; the sample only comes near it from above."""
    shape = SHAPES[name]
    for lo, hi, bound, sampled in bounds_and_minima(shape):
        assert bound <= sampled + 1e-12
        exact = expected_phi(shape, np.array([np.clip(shape.center, lo, hi)]))[0] if isinstance(shape, Disc) \
            else min(expected_phi(shape, np.array(np.meshgrid(*zip(lo, hi))).reshape(shape.dim, -1).T))
        assert bound == pytest.approx(exact, abs=1e-12)


@pytest.mark.parametrize("name", ["branch", "cylinder", "square", "cube", "union"])
def test_the_bound_of_a_capsule_or_box_never_exceeds_the_distance_over_the_box(name):
    """The distance between the box and the shape's bounding box: a lower bound of Phi where it is
    positive (where the boxes overlap it is 0 and Phi may be negative)."""
    results = bounds_and_minima(SHAPES[name], 60)
    for lo, hi, bound, sampled in results:
        assert bound <= max(sampled, 0.0) + 1e-12
    assert sum(bound > 0.05 for *_, bound, _ in results) >= 5  # far boxes are told apart


def test_the_bound_of_a_box_from_a_point_outside_is_its_distance():
    box = SHAPES["square"]
    arrays = ShapeArrays.of((box,))
    for x in ([1.3, 0.85], [0.1, 1.6], [-0.2, -0.1]):
        p = np.array(x)
        assert lower_bounds(p[None], p[None], arrays.offsets, arrays.kinds, arrays.params)[0, 0] == \
            pytest.approx(box.sdist(p[None])[0][0])


def test_the_bound_of_a_capsule_is_its_distance_straight_across_its_side():
    branch = Capsule((0.0, 1.0), (2.0, 1.0), 0.5)
    arrays = ShapeArrays.of((branch,))
    p = np.array([1.0, 3.0])
    assert lower_bounds(p[None], p[None], arrays.offsets, arrays.kinds, arrays.params)[0, 0] == pytest.approx(1.5)


SCENE = (Disc((0.3, 1.0), 0.25), Capsule((0.68, 0.2), (1.0, 1.6), 0.1), Disc((5.0, 5.0), 0.5))


def line(m: int = 3 * BLOCK + 7) -> np.ndarray:
    """Points rising along x = 0.55 (near the first disc and the capsule, far from the last disc)."""
    return np.column_stack((np.full(m, 0.55), np.linspace(0.0, 2.0, m)))


def brute_force(x: np.ndarray):
    each = np.array([expected_phi(s, x) for s in SCENE])  # (obstacles, points)
    return each


@pytest.mark.parametrize("margin", [0.05, 0.3])
def test_query_is_the_nearest_obstacle_wherever_it_is_within_the_margin(margin):
    x = line()
    field = DistanceField(SCENE)
    phi, normal = field.query(x, margin)
    each = brute_force(x)
    close = each.min(axis=0) < margin
    assert close.sum() >= 5 and (~close).sum() >= 5
    np.testing.assert_allclose(phi[close], each.min(axis=0)[close], atol=1e-8)
    np.testing.assert_allclose(normal[close], ShapeArrays.of(SCENE).sdist(x[close])[1], atol=1e-15)
    far = np.isinf(phi)
    assert np.all(each.min(axis=0)[far] >= margin) and np.all(normal[far] == 0)
    assert np.all(phi >= each.min(axis=0) - 1e-12)  # elsewhere the nearest of the obstacles evaluated


def test_without_the_broad_phase_every_point_is_evaluated_for_every_obstacle():
    """``evaluate`` with every block wanted (the computation the broad phase prunes) evaluates every
    point for every obstacle, merged or not, and the broad phase's query and pairs are its values
    wherever they are within the margin."""
    x = line()
    s = ShapeArrays.of(SCENE)
    counts = np.zeros(len(SCENE), dtype=np.int64)
    every = np.ones((-(-len(x) // BLOCK), len(SCENE)), dtype=np.bool_)
    nearest_phi, nearest_normal = evaluate(x, every, BLOCK, s.offsets, s.kinds, s.params, counts, True)
    each_phi, each_normal = evaluate(x, every, BLOCK, s.offsets, s.kinds, s.params, counts, False)
    np.testing.assert_array_equal(counts, [2 * len(x)] * len(SCENE))
    margin = 0.05
    phi, normal = DistanceField(SCENE).query(x, margin)
    close = nearest_phi[:, 0] < margin
    np.testing.assert_array_equal(phi[close], nearest_phi[close, 0])
    np.testing.assert_array_equal(normal[close], nearest_normal[close, 0])
    at, which, phi, normal = DistanceField(SCENE).near(x, margin)
    j, o = np.nonzero(each_phi < margin)
    np.testing.assert_array_equal(at, j)
    np.testing.assert_array_equal(which, o)
    np.testing.assert_array_equal(phi, each_phi[j, o])
    np.testing.assert_array_equal(normal, each_normal[j, o])


def test_the_broad_phase_skips_exactly_the_blocks_it_can_rule_out():
    """A block of BLOCK points (the last one shorter) is evaluated for an obstacle unless the bound
    over its bounding box reaches the margin: for a disc exactly when min Phi over that box is
    below the margin, for a capsule at least then and at most when the box comes within the
    margin of the capsule's bounding box; the far disc is never evaluated."""
    x = line()
    margin = 0.05
    field = DistanceField(SCENE)
    field.query(x, margin)
    blocks = [x[b:b + BLOCK] for b in range(0, len(x), BLOCK)]
    assert len(blocks[-1]) < BLOCK

    def evaluated(reach) -> int:
        return sum(len(block) for block in blocks if reach(block.min(axis=0), block.max(axis=0)) < margin)

    def min_phi(shape):  # min Phi over the block's box (a vertical segment here), sampled finely
        return lambda lo, hi: expected_phi(shape, np.column_stack((np.full(4001, lo[0]),
                                                                  np.linspace(lo[1], hi[1], 4001)))).min()

    def to_bounds(shape):  # the distance between the block's box and the shape's bounding box
        s_lo, s_hi = shape.bounds()
        return lambda lo, hi: np.linalg.norm(np.maximum(np.maximum(s_lo - hi, lo - s_hi), 0.0))

    disc, capsule, far = SCENE
    assert 0 < evaluated(min_phi(disc)) < len(x) and 0 < evaluated(min_phi(capsule))
    assert field.evaluations[0] == evaluated(min_phi(disc))
    assert evaluated(min_phi(capsule)) <= field.evaluations[1] <= evaluated(to_bounds(capsule))
    assert field.evaluations[2] == 0


def test_near_lists_every_pair_within_the_margin_by_point_then_obstacle():
    x = line()
    x[40] = (0.55, 1.0)  # a point near both the disc and the capsule
    margin = 0.3
    at, which, phi, normal = DistanceField(SCENE).near(x, margin)
    each = brute_force(x)
    j, o = np.nonzero(each.T < margin)
    np.testing.assert_array_equal(at, j)
    np.testing.assert_array_equal(which, o)
    assert len(set(which[at == 40])) == 2
    np.testing.assert_allclose(phi, each.T[j, o], atol=1e-8)
    for k in range(len(at)):
        np.testing.assert_allclose(normal[k], SCENE[which[k]].sdist(x[at[k]][None])[1][0], atol=1e-15)


def test_queries_without_points_or_obstacles():
    x = line(5)
    phi, normal = DistanceField(()).query(x, 1.0)
    assert np.all(np.isinf(phi)) and normal.shape == x.shape and not normal.any()
    phi, normal = DistanceField(SCENE).query(x[:0], 1.0)
    assert phi.shape == (0,) and normal.shape == (0, 2)
    for field, y in ((DistanceField(()), x), (DistanceField(SCENE), x[:0])):
        at, which, phi, normal = field.near(y, 1.0)
        assert len(at) == len(which) == len(phi) == 0 and normal.shape == (0, 2)
        assert at.dtype.kind == which.dtype.kind == "i"


def test_sdist_of_the_field_is_that_of_its_obstacles_and_is_not_counted():
    x = line()
    field = DistanceField(SCENE)
    phi, normal, which = field.sdist(x)
    np.testing.assert_allclose(phi, brute_force(x).min(axis=0), atol=1e-8)
    np.testing.assert_array_equal(which, brute_force(x).argmin(axis=0))
    assert not field.evaluations.any()


def test_a_single_point_is_queried_like_many():
    x = np.array([[0.55, 1.0]])  # on the disc's boundary, within 0.3 of the capsule
    phi, normal = DistanceField(SCENE).query(x, 0.3)
    np.testing.assert_allclose(phi, [expected_phi(SCENE[0], x)[0]], atol=1e-12)
    at, which, phi, normal = DistanceField(SCENE).near(x, 0.3)
    assert at.tolist() == [0, 0] and which.tolist() == [0, 1]


def test_every_point_of_a_block_counts_for_its_box():
    """One point near the disc among points far from every obstacle, in turn at each place of
    the first blocks: its block is evaluated (the other blocks are not) and the point gets its
    distance."""
    for i in range(BLOCK + 3):
        x = np.column_stack((np.full(BLOCK + 3, 3.0), np.linspace(0.0, 1.0, BLOCK + 3)))
        x[i] = (0.56, 1.0)
        phi, _ = DistanceField(SCENE).query(x, 0.05)
        block = np.arange(len(x)) // BLOCK == i // BLOCK
        np.testing.assert_allclose(phi[block], brute_force(x[block]).min(axis=0), atol=1e-12)
        assert phi[i] == pytest.approx(0.01, abs=1e-12) and np.isinf(phi[~block]).all()


def test_near_costs_the_evaluations_of_the_broad_phase_as_query_does():
    x = line()
    counts = []
    for ask in ("query", "near"):
        field = DistanceField(SCENE)
        getattr(field, ask)(x, 0.05)
        counts.append(field.evaluations.tolist())
    assert counts[0] == counts[1] and counts[0][2] == 0 and counts[0][0] < len(x)


def test_a_field_counts_its_evaluations_into_the_counter_it_is_given():
    """A run's distance field counts into the run's counter (``Work.distance_evaluations``), not a copy:
    the array given is the field's, its counts are a fresh field's, and it goes on from where it was."""
    counter = np.array([5, 0, 7], dtype=np.int64)
    field, fresh = DistanceField(SCENE, evaluations=counter), DistanceField(SCENE)
    field.near(line(), 0.05)
    fresh.near(line(), 0.05)
    assert field.evaluations is counter and fresh.evaluations.dtype == np.int64
    assert counter.tolist() == [5 + fresh.evaluations[0], fresh.evaluations[1], 7] and fresh.evaluations[0] > 0


def test_clinging_query_at_the_middles_is_query_there_with_the_broad_phase_s_cost():
    """``at_middles`` (the clinging query of (PSD2), from the tangents) gives what ``query`` gives at
    the segment middles P_l + ell_l k_l / 2, and evaluates the same distances: the far disc none."""
    nodes = np.vstack(([0.0, 0.0], line()))  # P_0 = 0
    steps = np.diff(nodes, axis=0)
    ell = np.linalg.norm(steps, axis=1)
    k = steps / ell[:, None]
    middles = nodes[:-1] + ell[:, None] * k / 2
    along, at = DistanceField(SCENE), DistanceField(SCENE)
    phi, normal = at.at_middles(k, ell, 0.05)
    expected_phi, expected_normal = along.query(middles, 0.05)
    np.testing.assert_array_equal(phi, expected_phi)
    np.testing.assert_array_equal(normal, expected_normal)
    assert np.isfinite(phi).sum() >= 5
    assert at.evaluations.tolist() == along.evaluations.tolist() and at.evaluations[2] == 0
    assert at.evaluations[0] < len(ell)


def test_clinging_queries_from_the_last_query_s_bounds_are_exact_below_the_margin_and_cost_less():
    """A stem that winds around a disc, 0.08 from it and then closer, turns a little and grows between
    queries (the clinging query of each step, with the bounds of the last,
    :class:`~stemsolver.shapes.field.MiddleBounds`): below the margin Phi and n are those of brute
    force at the new middles and of a fresh query, every middle below the margin is found, and after
    the first the queries evaluate fewer distances than fresh ones (the blocks' boxes reach the disc,
    their middles do not), the far disc none."""
    from stemsolver.shapes.field import MiddleBounds

    scene = (Disc((0.33, 0.0), 0.25), Disc((5.0, 5.0), 0.5))
    theta = np.linspace(np.pi, -0.5, 4 * BLOCK + 1)
    radius = np.where(theta > 0.3, 0.33, 0.27)  # Phi 0.08 over most of the turn, 0.02 at its end
    nodes = np.column_stack((0.33 + radius * np.cos(theta), radius * np.sin(theta)))
    steps = np.diff(nodes, axis=0)
    ell0 = np.linalg.norm(steps, axis=1)
    angle = np.arctan2(steps[:, 1], steps[:, 0])
    margin = 0.05
    carried, fresh = DistanceField(scene), DistanceField(scene)
    bounds = MiddleBounds(2, len(scene))
    for step in range(8):
        k = np.column_stack((np.cos(angle), np.sin(angle)))
        ell = np.resize(ell0, len(k))
        phi, normal = carried.at_middles(k, ell, margin, bounds)
        fresh_phi, fresh_normal = fresh.at_middles(k, ell, margin)
        points = np.vstack(([0.0, 0.0], np.cumsum(ell[:, None] * k, axis=0)))
        each = np.array([expected_phi(shape, points[:-1] + ell[:, None] * k / 2) for shape in scene]).min(axis=0)
        near = each < margin
        assert 0 < near.sum() < len(k) // 3
        assert np.array_equal(phi < margin, near) and np.array_equal(fresh_phi < margin, near)
        np.testing.assert_allclose(phi[near], each[near], rtol=0, atol=1e-13)
        np.testing.assert_array_equal(phi[near], fresh_phi[near])
        np.testing.assert_array_equal(normal[near], fresh_normal[near])
        if step == 0:
            first = carried.evaluations.copy()
            assert np.array_equal(first, fresh.evaluations)  # a first query is the broad phase's
        angle = np.append(angle + 1e-5 * np.sin(np.arange(len(angle)) / 9.0 + step), angle[-1])  # turn, grow
    later, later_fresh = carried.evaluations - first, fresh.evaluations - first
    assert carried.evaluations[1] == 0 and later[0] < 0.5 * later_fresh[0], (later, later_fresh)


def test_clinging_queries_carried_to_a_tail_that_swings_into_the_margin_find_every_middle_that_came_near():
    """The tail of a straight stem (its segments from 3 BLOCK on) swings about its first node by 0.03 rad a
    query, towards three small discs that its blocks reach at 0.02 when it has turned by 0.3 rad, and grows a
    segment a query, while the first three blocks stay where they were.  With the bounds of the last query
    (:class:`~stemsolver.shapes.field.MiddleBounds`) every middle that came below the margin is found, with
    brute force's Phi; and the bounds each query leaves are lower bounds of Phi over each block, equal to
    its least Phi where the block was evaluated (three blocks at the end), at or above the margin where it
    was not."""
    from stemsolver.shapes.field import MiddleBounds

    margin, ell0, tail, turn = 0.05, 0.01, 3 * BLOCK, 0.3
    kink = np.array([tail * ell0, 0.0])
    along, across = np.array([np.cos(turn), np.sin(turn)]), np.array([-np.sin(turn), np.cos(turn)])
    scene = (*(Disc(tuple(kink + r * along + 0.07 * across), 0.05) for r in (0.16, 0.48, 0.80)),
             Disc((5.0, 5.0), 0.5))
    carried, bounds = DistanceField(scene), MiddleBounds(2, len(scene))
    found = []
    for step in range(11):
        n = 6 * BLOCK + 5 + step
        angle = np.where(np.arange(n) < tail, 0.0, turn * step / 10)
        k, ell = np.column_stack((np.cos(angle), np.sin(angle))), np.full(n, ell0)
        phi, normal = carried.at_middles(k, ell, margin, bounds)
        middles = np.cumsum(ell[:, None] * k, axis=0) - ell[:, None] * k / 2
        each = np.array([expected_phi(shape, middles) for shape in scene])  # (obstacles, middles)
        near = each.min(axis=0) < margin
        assert np.array_equal(phi < margin, near), step
        np.testing.assert_allclose(phi[near], each.min(axis=0)[near], rtol=0, atol=1e-13)
        assert not near[:tail].any()
        least = np.array([each[:, b:b + BLOCK].min(axis=1) for b in range(0, n, BLOCK)])  # (blocks, obstacles)
        assert np.all(bounds.least <= least + 1e-13), step
        exact = np.isclose(bounds.least, least, rtol=0, atol=1e-13)
        assert np.all(exact | (bounds.least >= margin)), step
        found.append(sorted({j // BLOCK for j in np.flatnonzero(near)}))
    assert found[0] == [] and found[-1] == [3, 4, 5] and carried.evaluations[3] == 0, found


def test_a_pair_at_exactly_the_margin_is_not_near():
    disc = Disc((0.0, 0.0), 0.5)
    x = np.array([[0.75, 0.0], [0.625, 0.0]])  # Phi = 0.25 and 0.125, binary fractions
    at, which, phi, normal = DistanceField((disc,)).near(x, 0.25)
    assert at.tolist() == [1] and phi.tolist() == [0.125]


@pytest.mark.parametrize("n", [7, BLOCK, 3 * BLOCK + 5])
@pytest.mark.parametrize("dim", [2, 3])
def test_the_boxes_of_the_blocks_are_numpy_s_least_and_largest_coordinates(dim, n):
    """``block_bounds``: the box of each block of BLOCK consecutive points, against numpy's min and max
    over the block; for a straight line rising along every axis, each block's first and last points."""
    x = np.random.default_rng(n + dim).normal(size=(n, dim))
    lo, hi = block_bounds(x)
    blocks = [x[b:b + BLOCK] for b in range(0, n, BLOCK)]
    np.testing.assert_array_equal(lo, [block.min(axis=0) for block in blocks])
    np.testing.assert_array_equal(hi, [block.max(axis=0) for block in blocks])
    rising = np.outer(np.arange(n), np.full(dim, dim ** -0.5))
    lo, hi = block_bounds(rising)
    np.testing.assert_array_equal(lo, rising[::BLOCK])
    np.testing.assert_array_equal(hi, [rising[min(b + BLOCK, n) - 1] for b in range(0, n, BLOCK)])


@pytest.mark.parametrize("low, margin", [(0.0, 0.05), (-1.0, 0.05), (0.0, 0.3)],
                         ids=["near-the-first-blocks", "near-the-last-block", "wide-margin"])
def test_pairs_from_lower_bounds_are_the_pairs_of_the_broad_phase_at_the_cost_of_the_bounds_below_the_margin(
        low, margin):
    """``bounded_pairs`` gives the broad phase's pairs, a lower bound of every Phi_o(x_j), Phi itself where
    the broad phase evaluated it and at least the margin elsewhere, and its least value per block; after the
    points move by at most delta per coordinate (travel sqrt(2) delta: Phi is 1-Lipschitz), ``pairs_below``
    finds exactly the pairs of the moved points, evaluating only the pairs whose bound less the travel is
    below the margin (fewer than the broad phase), and keeps the bounds (Phi plus the travel where it
    evaluated) and their least values per block.  The points rise along x = 0.55 from y = ``low``: the disc
    and the capsule are near their first blocks or their last (of four, more than the obstacles), and with
    the wide margin near three blocks."""
    rng = np.random.default_rng(5)
    x = line() + [0.0, low]
    s = ShapeArrays.of(SCENE)
    lo, hi = block_bounds(x)
    counts = np.zeros(len(SCENE), dtype=np.int64)
    *pairs, seen, least = bounded_pairs(x, lo, hi, margin, s.offsets, s.kinds, s.params, counts)
    for got, expected in zip(pairs, DistanceField(SCENE).near(x, margin)):
        np.testing.assert_array_equal(got, expected)
    exact = brute_force(x).T
    assert np.all(seen <= exact + 1e-12)
    assert np.all(np.isclose(seen, exact, rtol=0, atol=1e-13) | (seen >= margin))
    delta = 0.01
    travel = np.sqrt(2) * delta
    moved = x + rng.uniform(-delta, delta, x.shape)
    evaluated = int((seen - travel < margin).sum())
    counts[:] = 0
    got = pairs_below(moved, seen, least, travel, margin, s.offsets, s.kinds, s.params, counts)
    broad = DistanceField(SCENE)
    for a, b in zip(got, broad.near(moved, margin)):
        np.testing.assert_array_equal(a, b)
    assert len(got[0]) > 0 and counts.sum() == evaluated < broad.evaluations.sum()
    exact = brute_force(moved).T
    assert np.all(seen - travel <= exact + 1e-12)
    assert np.all(np.isclose(seen - travel, exact, rtol=0, atol=1e-13) | (seen - travel >= margin))
    np.testing.assert_array_equal(least, [seen[b:b + BLOCK].min(axis=0) for b in range(0, len(x), BLOCK)])


def test_a_vine_winds_about_a_branch_s_own_axis_and_about_the_given_axis_elsewhere():
    """The winding's geometry of the outcomes: a capsule (a branch) has its own axis b - a and its middle as
    the centre; a ball, a box and a half-space wind about the axis given (as floats), their centre the
    shape's (none for the half-space)."""
    branch = Capsule((0.0, 0.0, 0.5), (1.0, 2.0, 0.5), 0.1)
    np.testing.assert_array_equal(branch.winding_axis((0, 0, 1)), [1.0, 2.0, 0.0])
    np.testing.assert_array_equal(branch.winding_center(), [0.5, 1.0, 0.5])
    for shape, centre in ((Disc((0.2, 0.3, 0.4), 0.2), [0.2, 0.3, 0.4]), (Box((1, 2, 3), (0.5, 0.5, 0.5)), [1, 2, 3]),
                          (HalfPlane((0.0, 0.0, 0.0), (0.0, 0.0, 1.0)), None)):
        axis = shape.winding_axis((0, 0, 1))
        assert axis.dtype == float and axis.tolist() == [0.0, 0.0, 1.0]
        if centre is None:
            assert shape.winding_center() is None
        else:
            np.testing.assert_array_equal(shape.winding_center(), centre)
