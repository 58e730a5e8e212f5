"""quaternion_from_rotation: the pose estimate's orientation, each branch of Shepperd's method."""
from __future__ import annotations

import math

import numpy as np
import pytest

from hexapod_kinematics.kinematics import quaternion_from_rotation, rotation_matrix


def _matrix(q) -> np.ndarray:
    """Rotation matrix of a unit quaternion (x, y, z, w)."""
    x, y, z, w = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def test_identity_and_a_quarter_turn_about_z():
    assert quaternion_from_rotation(np.eye(3)) == (0.0, 0.0, 0.0, 1.0)
    q = quaternion_from_rotation(rotation_matrix([0.0, 0.0, math.pi / 2]))
    np.testing.assert_allclose(q, [0.0, 0.0, math.sin(math.pi / 4), math.cos(math.pi / 4)],
                               atol=1e-15)


@pytest.mark.parametrize('axis', [0, 1, 2], ids=['x', 'y', 'z'])
def test_half_turns_use_the_largest_diagonal(axis):
    """Trace -1 (180 deg): the branch of the largest diagonal element, no division by 0."""
    angles = np.zeros(3)
    angles[axis] = math.pi
    q = np.array(quaternion_from_rotation(rotation_matrix(angles)))
    expected = np.zeros(4)
    expected[axis] = 1.0
    np.testing.assert_allclose(np.abs(q), expected, atol=1e-12)


def test_random_rotations_round_trip():
    rng = np.random.default_rng(3)
    for angles in rng.uniform(-math.pi, math.pi, (500, 3)):
        R = rotation_matrix(angles)
        q = quaternion_from_rotation(R)
        assert math.isclose(float(np.linalg.norm(q)), 1.0, abs_tol=1e-12)
        np.testing.assert_allclose(_matrix(q), R, atol=1e-12)
