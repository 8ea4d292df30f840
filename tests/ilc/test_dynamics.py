import numpy as np
import pytest

from ilc.dynamics import (
    ArmParameters, coriolis_matrix, euler_lagrange_torque, gravity_vector, inertia_matrix,
    inertia_matrix_derivative, joint_acceleration, newton_euler_torque,
)
from ilcbase.errors import ConfigError

RNG = np.random.default_rng(42)
STATES = [(RNG.uniform(-np.pi, np.pi, 2), RNG.uniform(-3, 3, 2), RNG.uniform(-10, 10, 2)) for _ in range(50)]


def test_default_arm_is_the_solid_thesis_bars():
    arm = ArmParameters.default()
    assert arm.m1 == pytest.approx(2700 * 0.74 * 0.05**2) and arm.m2 == pytest.approx(2700 * 0.475 * 0.05**2)
    assert (arm.a1, arm.a2) == (0.5, 0.4) and arm.gravity == 0.0
    assert abs(arm.a1 - arm.a2) <= 0.2 - 0.05 and arm.a1 + arm.a2 >= 0.8 + 0.05  # reaches the circle


@pytest.mark.parametrize("gravity", [0.0, 9.81])
def test_inertia_matrix_is_symmetric_positive_definite(gravity):
    arm = ArmParameters.from_bars(gravity=gravity)
    q = np.stack([np.zeros(361), np.radians(np.arange(-180, 181))], axis=1)
    M = inertia_matrix(q, arm)
    np.testing.assert_array_equal(M, np.swapaxes(M, -1, -2))
    assert np.linalg.eigvalsh(M).min() > 0


def test_mdot_minus_2c_is_skew_symmetric():
    arm = ArmParameters.default()
    for q, qd, _ in STATES:
        N = inertia_matrix_derivative(q, qd, arm) - 2 * coriolis_matrix(q, qd, arm)
        x = RNG.normal(size=2)
        assert x @ N @ x == pytest.approx(0.0, abs=1e-12)
        # and dM/dt is the derivative of M along the motion
        h = 1e-6
        numeric = (inertia_matrix(q + h * qd, arm) - inertia_matrix(q - h * qd, arm)) / (2 * h)
        np.testing.assert_allclose(inertia_matrix_derivative(q, qd, arm), numeric, atol=1e-8)


@pytest.mark.parametrize("gravity", [0.0, 9.81])
def test_euler_lagrange_and_newton_euler_torques_agree(gravity):
    arm = ArmParameters.from_bars(gravity=gravity)
    for q, qd, qdd in STATES:
        el = euler_lagrange_torque(q, qd, qdd, arm)
        np.testing.assert_allclose(newton_euler_torque(q, qd, qdd, arm), el, rtol=1e-12, atol=1e-12)
        matrix_form = inertia_matrix(q, arm) @ qdd + coriolis_matrix(q, qd, arm) @ qd + gravity_vector(q, arm)
        np.testing.assert_allclose(matrix_form, el, rtol=1e-12, atol=1e-12)  # (2.32)-(2.34)
        np.testing.assert_allclose(joint_acceleration(q, qd, el, arm), qdd, rtol=1e-10, atol=1e-10)


def test_gravity_is_the_gradient_of_the_potential_energy():
    arm = ArmParameters.from_bars(gravity=9.81)

    def potential(q):
        y1 = arm.lc1 * np.sin(q[0])
        y2 = arm.a1 * np.sin(q[0]) + arm.lc2 * np.sin(q[0] + q[1])
        return arm.gravity * (arm.m1 * y1 + arm.m2 * y2)

    q, h = np.array([0.3, -1.1]), 1e-6
    grad = [(potential(q + h * e) - potential(q - h * e)) / (2 * h) for e in np.eye(2)]
    np.testing.assert_allclose(gravity_vector(q, arm), grad, rtol=1e-8)


def test_bad_parameters():
    with pytest.raises(ConfigError, match="arm parameter 'm1' = -1.0"):
        ArmParameters(0.5, 0.4, -1.0, 1.0, 0.25, 0.2, 0.1, 0.1)
