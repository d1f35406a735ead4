"""The vector algebra of stemsolver.geometry.vectors against independent computations.

The rotations (R) against complex multiplication in the plane and scipy's
rotation vectors in space, the arc-length sums against numpy's cumulative sums,
the planar cross product and spin against the spatial ones of the embedding
(x, y) -> (x, 0, y), w -> (0, -w, 0) that the module's docstring states.
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from stemsolver.geometry.vectors import (MEDIUM_TURN, SHORT_TURN, SMALL_TURN, columns, cos_sin_near, cross,
                                         midpoint_sums, near_turns, node_sums, nodes_and_middles, rotate,
                                         segment_middles, spin, turn, up)

RNG = np.random.default_rng(12)


def embed(v: np.ndarray) -> np.ndarray:
    """Planar vectors (x, y) as the spatial (x, 0, y)."""
    return np.stack((v[..., 0], np.zeros(v.shape[:-1]), v[..., 1]), axis=-1)


def test_up_is_the_last_unit_vector():
    assert up(2).tolist() == [0.0, 1.0]
    assert up(3).tolist() == [0.0, 0.0, 1.0]


def test_the_planar_cross_product_and_spin_are_those_of_the_embedding():
    a, b, w = RNG.normal(size=(5, 2)), RNG.normal(size=(5, 2)), RNG.normal(size=5)
    np.testing.assert_allclose(cross(a, b), -np.cross(embed(a), embed(b))[:, 1], rtol=1e-13)
    w3 = np.stack((np.zeros(5), -w, np.zeros(5)), axis=-1)
    np.testing.assert_allclose(embed(spin(w, a)), np.cross(w3, embed(a)), rtol=1e-13, atol=1e-15)


@pytest.mark.parametrize("shape", [(2,), (3, 4), ()], ids=str)
def test_cross_and_spin_act_over_the_last_axis_whatever_the_leading_shape(shape):
    """A single vector, two of them (a leading axis of length 2 is not a plane) and a grid of them."""
    for d in (2, 3):
        a, b = RNG.normal(size=shape + (d,)), RNG.normal(size=shape + (d,))
        w = RNG.normal(size=shape + (() if d == 2 else (3,)))
        if d == 2:
            np.testing.assert_allclose(cross(a, b), a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0], rtol=1e-14)
            np.testing.assert_allclose(embed(spin(w, b)), np.cross(np.stack((0 * w, -w, 0 * w), axis=-1), embed(b)),
                                       rtol=1e-13, atol=1e-15)
        else:
            np.testing.assert_array_equal(cross(a, b), np.cross(a, b))
            np.testing.assert_array_equal(spin(w, b), np.cross(w, b))


def test_integer_vectors_turn_as_their_float_values():
    v = np.array([[1, 0], [0, 2], [3, -1]])
    w = np.array([0.5, 1.0, -2.0])
    np.testing.assert_array_equal(rotate(v, w), rotate(v.astype(float), w))
    v3 = np.array([[1, 0, 0], [0, 2, 1]])
    w3 = np.array([[0.0, 0.0, 0.5], [0.3, -0.2, 1.0]])
    np.testing.assert_array_equal(rotate(v3, w3), rotate(v3.astype(float), w3))


def test_the_spatial_cross_product_and_spin_are_numpys():
    a, b = RNG.normal(size=(4, 3)), RNG.normal(size=(4, 3))
    np.testing.assert_array_equal(cross(a, b), np.cross(a, b))
    np.testing.assert_array_equal(spin(a, b), np.cross(a, b))


@pytest.mark.parametrize("shape", [(9,), (9, 1)])
def test_the_planar_rotation_is_complex_multiplication(shape):
    """Angles over several turns, and within SMALL_TURN of 1 rad (where a polynomial about the wrong angle
    would be taken)."""
    v, w = RNG.normal(size=(9, 2)), np.concatenate((RNG.uniform(-4, 4, size=6), [1.0, 1 - 0.6 * SMALL_TURN,
                                                                                 1 + 0.9 * SMALL_TURN]))
    turned = (v[:, 0] + 1j * v[:, 1]) * np.exp(1j * w)
    np.testing.assert_allclose(rotate(v, w.reshape(shape)), np.stack((turned.real, turned.imag), axis=-1),
                               rtol=1e-13, atol=1e-14)


def test_the_spatial_rotation_is_the_exponential_of_the_rotation_vector():
    """Rotation vectors of length up to 3, and within SMALL_TURN of 1 rad."""
    v, direction = RNG.normal(size=(11, 3)), RNG.normal(size=(11, 3))
    size = np.concatenate((RNG.uniform(0, 3, size=8), [1.0, 1 - 0.6 * SMALL_TURN, 1 + 0.9 * SMALL_TURN]))
    w = direction / np.linalg.norm(direction, axis=1)[:, None] * size[:, None]
    np.testing.assert_allclose(rotate(v, w), Rotation.from_rotvec(w).apply(v), rtol=1e-12, atol=1e-13)


@pytest.mark.parametrize("d", [2, 3])
def test_a_step_turns_the_segments_by_dt_i_and_the_extension_by_dt_i_at_the_tip(d):
    """``turn``: k_l <- R[dt I_l] k_l for the first len(k) rows of I (Psi taken at a state later in the
    step has more segments) and k_ext <- R[dt I_tip] k_ext; against complex multiplication in the plane
    and scipy's rotation in space."""
    n, m, dt = 5, 7, 0.3
    k, k_ext = RNG.normal(size=(n, d)), RNG.normal(size=d)
    if d == 2:
        inner, total = RNG.uniform(-2, 2, m), 1.7
        turned = (k[:, 0] + 1j * k[:, 1]) * np.exp(1j * dt * inner[:n])
        tip = (k_ext[0] + 1j * k_ext[1]) * np.exp(1j * dt * total)
        expected, expected_ext = np.column_stack((turned.real, turned.imag)), np.array([tip.real, tip.imag])
    else:
        inner, total = RNG.normal(size=(m, 3)), RNG.normal(size=3)
        expected = Rotation.from_rotvec(dt * inner[:n]).apply(k)
        expected_ext = Rotation.from_rotvec(dt * total).apply(k_ext)
    got, got_ext = turn(k, k_ext, inner, total, dt)
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-14)
    np.testing.assert_allclose(got_ext, expected_ext, rtol=0, atol=1e-14)


def test_a_planar_scene_turns_the_same_in_space():
    v, w = RNG.normal(size=(5, 2)), RNG.uniform(-3, 3, size=5)
    w3 = np.stack((np.zeros(5), -w, np.zeros(5)), axis=-1)
    np.testing.assert_allclose(embed(rotate(v, w)), rotate(embed(v), w3), rtol=1e-12, atol=1e-13)


def test_a_zero_rotation_and_a_rotation_about_the_vector_itself_leave_it_alone():
    v = RNG.normal(size=(3, 3))
    np.testing.assert_array_equal(rotate(v, np.zeros((3, 3))), v)
    np.testing.assert_allclose(rotate(v, 0.7 * v), v, rtol=1e-13, atol=1e-14)


@pytest.mark.parametrize("r", [1, 3])
def test_midpoint_sums_are_the_integral_at_each_middle_and_over_all(r):
    x, ell = RNG.normal(size=(7, r)), RNG.uniform(0.1, 1.0, size=7)
    pieces = x * ell[:, None]
    inner, total = midpoint_sums(x, ell)
    np.testing.assert_allclose(inner, np.cumsum(pieces, axis=0) - pieces / 2, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(total, pieces.sum(axis=0), rtol=1e-13)


@pytest.mark.parametrize("d", [2, 3])
def test_node_sums_start_at_the_root_and_add_each_segment(d):
    k, ell = RNG.normal(size=(6, d)), RNG.uniform(0.1, 1.0, size=6)
    P = node_sums(k, ell)
    assert P.shape == (7, d)
    np.testing.assert_allclose(P, np.vstack((np.zeros(d), np.cumsum(ell[:, None] * k, axis=0))), rtol=1e-13)


@pytest.mark.parametrize("d", [2, 3])
def test_nodes_and_middles_are_numpy_s_running_sums_to_the_bit(d):
    """P_0 = 0, P_{i+1} = P_i + ell_i k_i summed in order (numpy's cumsum) and M_i = P_i + ell_i k_i / 2, to the
    last bit, in one pass; no middles when not asked for; node_sums and segment_middles are its two parts."""
    k, ell = RNG.normal(size=(9, d)), RNG.uniform(0.1, 1.0, size=9)
    P, M = nodes_and_middles(k, ell, True)
    nodes = np.vstack((np.zeros(d), np.cumsum(ell[:, None] * k, axis=0)))
    np.testing.assert_array_equal(P, nodes)
    np.testing.assert_array_equal(M, nodes[:-1] + 0.5 * ell[:, None] * k)
    P_only, none = nodes_and_middles(k, ell, False)
    np.testing.assert_array_equal(P_only, P)
    assert none.shape == (0, d)
    np.testing.assert_array_equal(node_sums(k, ell), P)
    np.testing.assert_array_equal(segment_middles(k, ell), M)


def test_columns():
    w2, w3 = RNG.normal(size=4), RNG.normal(size=(4, 3))
    assert columns(w2).shape == (4, 1) and columns(w3).shape == (4, 3)
    np.testing.assert_array_equal(columns(w2)[:, 0], w2)


def test_cosine_and_sine_by_angle_addition_are_the_library_s_to_rounding():
    """cos and sin of an angle from a reference's by angle addition, the change's by its Taylor
    polynomials below SMALL_TURN (each degree on its range, at its ends too): within 2 ulp of the
    library's; the library beyond; exactly the reference at the reference."""
    rng = np.random.default_rng(3)
    ends = np.array([SHORT_TURN, MEDIUM_TURN, SMALL_TURN]) * (1 - 1e-16)
    for ref in rng.uniform(-7.0, 7.0, 50):
        c_ref, s_ref = np.cos(ref), np.sin(ref)
        assert cos_sin_near(ref, ref, c_ref, s_ref) == (c_ref, s_ref)
        sizes = np.concatenate((10.0 ** rng.uniform(-9, np.log10(SMALL_TURN), 60), ends, [0.3, 2.0]))
        for d in sizes * rng.choice([-1.0, 1.0], len(sizes)):
            c, s = cos_sin_near(ref + d, ref, c_ref, s_ref)
            assert abs(c - np.cos(ref + d)) <= 4.5e-16 and abs(s - np.sin(ref + d)) <= 4.5e-16
    assert cos_sin_near(0.0, 0.0, 1.0, 0.0) == (1.0, 0.0)


def test_the_cosines_and_sines_of_a_whole_iterate_are_those_of_cos_sin_near_row_by_row():
    """``near_turns``, the loop of an iterate's cosines and sines, gives every row the numbers
    ``cos_sin_near`` gives it (the same bits), on rows of each polynomial's range, at its ends, beyond
    SMALL_TURN and at the reference, and leaves the angles as they were; a reference that is the row
    itself keeps its cosine and sine."""
    rng = np.random.default_rng(5)
    ends = np.array([SHORT_TURN, MEDIUM_TURN, SMALL_TURN])
    sizes = np.concatenate((10.0 ** rng.uniform(-9, np.log10(SMALL_TURN), 200), ends * (1 - 1e-16), ends,
                            [0.0, 0.3, 2.0, 7.0]))
    d = rng.permutation(sizes * rng.choice([-1.0, 1.0], len(sizes)))
    angles = rng.uniform(-7.0, 7.0, len(d))
    ref = np.column_stack((angles, np.cos(angles), np.sin(angles)))
    turns = np.zeros((len(d), 3))
    turns[:, 0] = angles + d
    near_turns(turns, ref)
    expected = np.array([cos_sin_near(a, *row) for a, row in zip(turns[:, 0], ref)])
    np.testing.assert_array_equal(turns[:, 1:], expected)
    np.testing.assert_array_equal(turns[:, 0], angles + d)
    still = ref.copy()
    near_turns(still, ref)
    np.testing.assert_array_equal(still, ref)


def test_each_taylor_polynomial_truncates_below_its_bound_up_to_the_end_of_its_range():
    """From the angle 0, cos d and sin d are the polynomials themselves: against the extended-precision
    cosine and sine, within one rounding of the result (half an ulp, and a few ulp of the terms) plus
    1e-17 of truncation, at the end of each polynomial's range, where its truncation is largest."""
    for end in (SHORT_TURN, MEDIUM_TURN, SMALL_TURN):
        for d in np.array([1 - 1e-16, 0.999, 0.9]) * end:
            c, s = cos_sin_near(d, 0.0, 1.0, 0.0)
            exact_c, exact_s = np.cos(np.longdouble(d)), np.sin(np.longdouble(d))
            assert abs(np.longdouble(c) - exact_c) <= 1.2e-16, (end, d)
            assert abs(np.longdouble(s) - exact_s) <= 1e-17 + 2 * np.spacing(s), (end, d)
