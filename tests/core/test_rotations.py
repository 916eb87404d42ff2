import numpy as np
from hypothesis import given

from robobarista_core import rotations
from tests.core.strategies import unit_quaternions


@given(unit_quaternions(), unit_quaternions())
def test_angle_between_is_symmetric_and_sign_invariant(a, b):
    ab = rotations.angle_between(a, b)
    assert np.isclose(ab, rotations.angle_between(b, a), atol=1e-12)
    assert np.isclose(ab, rotations.angle_between(a, -np.asarray(b)), atol=1e-12)
    assert 0.0 <= ab <= np.pi + 1e-12


@given(unit_quaternions())
def test_angle_between_equal_rotations_is_exactly_zero(q):
    assert rotations.angle_between(q, q) == 0.0


def test_angle_between_matches_axis_angle():
    for angle in (1e-7, 0.01, 0.5, 2.0, np.pi):
        q = rotations.from_axis_angle([0, 0, 1], angle)
        assert np.isclose(rotations.angle_between(rotations.IDENTITY, q), angle, rtol=1e-12)


@given(unit_quaternions())
def test_matrix_roundtrip(q):
    back = rotations.from_matrix(rotations.to_matrix(q))
    assert rotations.angle_between(q, back) < 1e-7


@given(unit_quaternions(), unit_quaternions())
def test_multiply_composes_rotation_matrices(a, b):
    left = rotations.to_matrix(rotations.multiply(a, b))
    right = rotations.to_matrix(a) @ rotations.to_matrix(b)
    np.testing.assert_allclose(left, right, atol=1e-9)


@given(unit_quaternions(), unit_quaternions())
def test_slerp_hits_endpoints_and_halves_the_angle(a, b):
    path = rotations.slerp(a, b, [0.0, 0.5, 1.0])
    assert rotations.angle_between(path[0], a) < 1e-7
    assert rotations.angle_between(path[2], b) < 1e-7
    total = rotations.angle_between(a, b)
    assert np.isclose(rotations.angle_between(a, path[1]), total / 2, atol=1e-6)


def test_rotate_turns_x_into_y_about_z():
    q = rotations.from_axis_angle([0, 0, 1], np.pi / 2)
    np.testing.assert_allclose(rotations.rotate(q, [1, 0, 0]), [0, 1, 0], atol=1e-12)
