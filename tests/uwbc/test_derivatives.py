"""Derivatives of the reference trajectory (wbdata/uwbc/derivatives.py)."""

from __future__ import annotations

import numpy as np
import pytest

from wbdata.rotations import axis_angle_to_matrix, matrix_to_quat_wxyz
from wbdata.uwbc.derivatives import angular_velocity_body_rad_s, derivative_valid, time_derivative


def test_linear_derivative_central_inside_one_sided_at_ends():
    x = np.array([0.0, 1.0, 4.0, 9.0])
    np.testing.assert_allclose(time_derivative(x, 10.0), [10.0, 20.0, 40.0, 50.0])
    with pytest.raises(ValueError, match="at least 2"):
        time_derivative(np.zeros(1), 10.0)


@pytest.mark.parametrize("world", [True, False])
def test_angular_velocity_exact_for_constant_rates(world):
    fps, n = 30.0, 40
    omega = np.array([0.4, -1.1, 2.0])
    t = np.arange(n) / fps
    r0 = axis_angle_to_matrix(np.array([0.3, 0.2, -0.5]))
    steps = axis_angle_to_matrix(omega[None] * t[:, None])
    rot = steps @ r0 if world else r0 @ steps
    body = angular_velocity_body_rad_s(matrix_to_quat_wxyz(rot), fps)
    expected = np.einsum("tji,j->ti", rot, omega) if world else np.tile(omega, (n, 1))
    np.testing.assert_allclose(body, expected, atol=1e-10)


def test_angular_velocity_ignores_quaternion_sign_flips():
    fps, n = 50.0, 20
    t = np.arange(n) / fps
    q = matrix_to_quat_wxyz(axis_angle_to_matrix(np.stack([0 * t, 0 * t, 1.5 * t], 1)))
    q[::3] *= -1
    np.testing.assert_allclose(angular_velocity_body_rad_s(q, fps)[:, 2], 1.5, atol=1e-10)


def test_derivative_validity_stencil():
    valid = np.array([1, 1, 1, 0, 1, 1, 1, 1, 0, 1], bool)
    np.testing.assert_array_equal(derivative_valid(valid), [1, 1, 0, 0, 0, 1, 1, 0, 0, 0])
